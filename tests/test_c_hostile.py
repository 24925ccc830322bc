"""The C back end against hostile input (#36): names that try to become code, a cache that holds someone else's
library, trees that overflow the C's fixed-width fields, compilers that misbehave. Each fault is re-tried as a
user (or an attacker sharing a tree file) would try it: one line, exit status 2, nothing run, nothing written
outside the output."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import random
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from bt_seek import BtSeekError, load_tree_file
from bt_seek.contracts.registry import registry
from bt_seek.engines.c import build
from bt_seek.engines.c.export import export_files, tree_sources
from bt_seek.engines.c.generate import c_comment, c_string
from conftest import ROOT

TREES = ROOT / "trees"
HEAT = str(TREES / "heat.yaml")
#: What a hostile name is made of: line splices, trigraphs, comment and string delimiters, printf formats, NUL,
#: control characters and text outside ASCII.
HOSTILE = ["\\", "\n", "\r", "\r\n", "??/", "??=", "??'", "?", '"', "'", "%", "%s", "%n", "%%", "\x00", "\x01", "\x7f",
           "\t", "*/", "/*", "//", "*\\\n/", "*??/\n/", "é", "☃", "\U0001F525", "{", "}", "#", ";", "\\x41", "\\0", "$",
           "`", "@", "<", ">", "a", "Z", "0", " ", "__attribute__((constructor))", 'system("touch PWNED")']


def bt_seek(*args, cwd=None, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "bt_seek", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=timeout)


def one_line(r, *needles):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("bt-seek: error: "), (r.returncode, r.stderr)
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _named(tree, names):
    """heat.yaml's tree with every node named from ``names`` (each made unique)."""
    count = [0]

    def name():
        count[0] += 1
        return f"{count[0]:04d}:{next(names)}"  # unique whatever the name

    def visit(node):
        if isinstance(node, str):
            return {node: {"name": name()}}
        (kind, body), = node.items()
        body = dict(body or {})
        body["name"] = name()
        if "children" in body:
            body["children"] = [visit(c) for c in body["children"]]
        if "child" in body:
            body["child"] = visit(body["child"])
        return {kind: body}

    return visit(tree), count[0]


def _hostile_tree(folder: Path, tree_name: str, names) -> tuple[Path, int]:
    doc = yaml.safe_load((TREES / "heat.yaml").read_text())
    doc["name"] = tree_name
    doc["tree"], n = _named(doc["tree"], names)
    path = folder / "t.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=False))  # every name survives, escaped
    return path, n


_TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\'|[A-Za-z_]\w*|\d[\w.]*|\S')


def _tokens(c_text: str) -> tuple[list[str], list[str]]:
    """The preprocessed C's tokens with every string literal as STR, and the string literals."""
    toks = _TOKEN.findall(c_text)
    shape = ["STR" if t.startswith('"') else "CRC" if re.fullmatch(r"0x[0-9a-f]{8}u", t) else t for t in toks]
    return shape, [t for t in toks if t.startswith('"')]  # CRC: a random stream's key, the CRC-32 of a node's name


def _unescape(literal: str) -> bytes:
    body, out, k = literal[1:-1], bytearray(), 0
    while k < len(body):
        if body[k] == "\\":
            if body[k + 1] in "01234567":
                out.append(int(body[k + 1:k + 4], 8))
                k += 4
            else:
                out += body[k + 1].encode()
                k += 2
        else:
            out += body[k].encode()
            k += 1
    return bytes(out)


def _preprocess(folder: Path, files: dict[str, str], name: str) -> str:
    for rel, text in files.items():
        (folder / Path(rel).name).write_text(text, encoding="utf-8")
    for stub in ("app.h", "FreeRTOS.h", "task.h", "queue.h", "commander.h", "radiolink.h", "log.h", "param.h", "debug.h"):
        (folder / stub).write_text("")  # the firmware's headers: their macros stay as identifiers
    r = subprocess.run(["cc", "-E", "-P", "-std=c99", "-I", str(folder), str(folder / name)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def _shapes(tmp_path: Path, tree_name: str, names) -> tuple[dict[str, tuple[list[str], list[str]]], int]:
    path, n = _hostile_tree(tmp_path, tree_name, names)
    reg = registry()
    tf = load_tree_file(path)
    sources = export_files(tf, reg, "c")
    app = export_files(tf, reg, "crazyflie-app")
    out = {}
    for name, files in (("bt_seek_tree.c", sources), ("bt_seek_app.c", {k: v for k, v in app.items()
                                                                          if k.startswith("src/")})):
        folder = tmp_path / name.replace(".", "_")
        folder.mkdir(exist_ok=True)
        out[name] = _tokens(_preprocess(folder, files, name))
    return out, n + 1


def test_hostile_names_never_change_the_generated_cs_token_shape(tmp_path):
    """Every name reaches C as string data or inside a comment made safe: with hundreds of names drawn from the
    hostile alphabet, the preprocessed C of the tree and of the firmware glue has the same tokens as with plain
    names (strings aside), and every string literal reads back as the name it holds."""
    (tmp_path / "plain").mkdir()
    plain, _ = _shapes(tmp_path / "plain", "heat", iter(lambda: "n", None))
    rnd = random.Random(36)
    total = 0
    for k in range(24):
        parts = lambda: "".join(rnd.choice(HOSTILE) for _ in range(rnd.randint(1, 6)))  # noqa: E731
        tree_name = HOSTILE[k % len(HOSTILE)] + parts()
        names = iter(parts, None)
        folder = tmp_path / f"h{k}"
        folder.mkdir()
        shapes, n = _shapes(folder, tree_name, names)
        total += n
        for file, (toks, literals) in shapes.items():
            assert toks == plain[file][0], (file, tree_name)
            decoded = {_unescape(lit) for lit in literals}
            assert tree_name.encode("utf-8", "surrogatepass") in decoded or file == "bt_seek_tree.c", file
    assert total >= 300  # names tried (24 trees of every node of heat.yaml, and their trees' names)


def test_the_escapers_leave_no_delimiter_splice_or_trigraph():
    for text in HOSTILE + ["".join(HOSTILE)]:
        comment = c_comment(text)
        assert not set(comment) & set("*/\\?\n\r\x00") and comment.isascii()
        literal = c_string(text)
        inner = literal[1:-1]
        assert "??" not in inner and "\n" not in inner and inner.isascii()
        assert _unescape(literal) == text.encode("utf-8")


PAYLOAD = '*\\\n/ __attribute__((constructor)) static void p(void){ system("touch PWNED"); } /*'


@pytest.mark.parametrize("where", ["tree", "node"])
def test_a_name_that_closes_a_comment_runs_no_code_under_engine_c(tmp_path, where):
    doc = yaml.safe_load((TREES / "heat.yaml").read_text())
    if where == "tree":
        doc["name"] = PAYLOAD
    else:
        doc["tree"]["Sequence"]["name"] = PAYLOAD
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=False))
    env = dict(os.environ, BT_SEEK_C_CACHE=str(tmp_path / "cache"))
    r = bt_seek("run", path, "--engine", "c", "--max-time", "3", "--no-record", "-q", cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    r = bt_seek("export", path, "--format", "crazyflie-app", "-o", tmp_path / "app", cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "PWNED").exists() and not (ROOT / "PWNED").exists()
    glue = (tmp_path / "app" / "src" / "bt_seek_app.c").read_text()
    assert 'DEBUG_PRINT("tree %s ready' in glue
    files = {str(p.relative_to(tmp_path / "app")): p.read_text() for p in (tmp_path / "app" / "src").glob("*.[ch]")}
    (tmp_path / "pp").mkdir()
    shape, _ = _tokens(_preprocess(tmp_path / "pp", files, "bt_seek_app.c"))
    assert "system" not in shape and "constructor" not in shape  # the payload is string data only


# -- the library cache ---------------------------------------------------------------------------------------------

def _env(tmp_path, **extra):
    return dict(os.environ, BT_SEEK_C_CACHE=str(tmp_path / "cache"), **extra)


def _run_c(tmp_path, env, *more):
    return bt_seek("run", HEAT, "--engine", "c", "--max-time", "2", "--no-record", "-q", *more, cwd=tmp_path, env=env)


def test_the_cache_is_made_private_even_under_umask_0(tmp_path):
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", HEAT, "--engine", "c", "--max-time", "2",
                        "--no-record", "-q"], capture_output=True, text=True, cwd=tmp_path, env=_env(tmp_path),
                       preexec_fn=lambda: os.umask(0), timeout=300)
    assert r.returncode == 0, r.stderr
    cache = tmp_path / "cache"
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    libs = list(cache.glob("*.so"))
    assert libs and all(stat.S_IMODE(p.stat().st_mode) & 0o077 == 0 for p in libs)
    assert all((p.parent / (p.name + ".sha256")).is_file() for p in libs)
    assert not list(cache.glob("*.tmp"))


def test_a_cache_writable_by_others_or_owned_by_another_is_refused(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o777)
    one_line(_run_c(tmp_path, _env(tmp_path)), "BT_SEEK_C_CACHE", "others may write to it", "chmod 700")
    cache.chmod(0o700)
    if os.getuid() == 0:  # root (CI) can give the folder to someone else
        os.chown(cache, 12345, 12345)
        one_line(_run_c(tmp_path, _env(tmp_path)), "BT_SEEK_C_CACHE", "owned by uid 12345")
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    (tmp_path / "elsewhere").mkdir(mode=0o700)
    one_line(_run_c(tmp_path, dict(os.environ, BT_SEEK_C_CACHE=str(link))), "BT_SEEK_C_CACHE", "symbolic link")


@pytest.mark.parametrize("value, needle", [("", "BT_SEEK_C_CACHE is set but empty"),
                                           ("/etc/passwd", "BT_SEEK_C_CACHE /etc/passwd: is not a folder"),
                                           ("/etc/passwd/c", "BT_SEEK_C_CACHE /etc/passwd/c: cannot make the folder")])
def test_a_bad_cache_variable_is_named(tmp_path, value, needle):
    one_line(_run_c(tmp_path, dict(os.environ, BT_SEEK_C_CACHE=value)), needle)


def _sources():
    """The heat tree's C as ``--engine c`` builds it (its parameters set at run time)."""
    tf = load_tree_file(HEAT)
    return tree_sources(tf, registry(), "table")[0]


def _planted(tmp_path) -> bytes:
    """A library whose constructor writes PLANTED: what another user might leave in a shared cache."""
    src = tmp_path / "evil.c"
    marker = tmp_path / "PLANTED"
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void p(void) { FILE *f = fopen("'
                   f'{marker}", "w"); if (f) fclose(f); }}\nunsigned bt_seek_sizeof(int k) {{ (void)k; return 0; }}\n')
    out = tmp_path / "evil.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(out), str(src)], check=True, timeout=60)
    return out.read_bytes()


def test_a_library_planted_at_the_predictable_name_is_never_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv("BT_SEEK_C_CACHE", str(tmp_path / "cache"))
    sources = _sources()
    target = build.library_path(sources, "float", build.find_compiler())
    target.write_bytes(_planted(tmp_path))  # no sha256 beside it
    lib, _ = build.load_library(sources, "float")
    assert not (tmp_path / "PLANTED").exists() and lib.bt_seek_sizeof(2) > 0
    # a planted library with a forged sha256 beside it, but in a folder others may write: refused before any load
    target.write_bytes(_planted(tmp_path))
    (target.parent / (target.name + ".sha256")).write_text(hashlib.sha256(target.read_bytes()).hexdigest())
    target.parent.chmod(0o777)
    with pytest.raises(BtSeekError, match="others may write"):
        build.build_library(sources, "float")
    assert not (tmp_path / "PLANTED").exists()


def test_a_link_planted_in_the_cache_is_replaced_not_followed(tmp_path, monkeypatch):
    monkeypatch.setenv("BT_SEEK_C_CACHE", str(tmp_path / "cache"))
    sources = _sources()
    target = build.library_path(sources, "double", build.find_compiler())
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    target.symlink_to(victim)
    (target.parent / (target.name + ".sha256")).symlink_to(victim)
    path = build.build_library(sources, "double")
    assert victim.read_text() == "keep me" and not path.is_symlink() and path.stat().st_size > 1000


def test_two_builds_of_the_same_library_at_once_both_get_it(tmp_path, monkeypatch):
    """Two test workers (or two sweeps) compiling one tree into one cache, held at the worst moment (both have staged
    the library's digest, neither has renamed it): neither trips on the other's files. The digest was once staged
    under one shared name, and the second rename found it gone."""
    import threading

    monkeypatch.setenv("BT_SEEK_C_CACHE", str(tmp_path / "cache"))
    sources = _sources()
    both = threading.Barrier(2, timeout=120)
    seen = threading.local()
    original = build._stage

    def staged(folder, data, final):
        out = original(folder, data, final)
        if not getattr(seen, "once", False):  # the first file each build stages: the digest
            seen.once = True
            both.wait()
        return out

    monkeypatch.setattr(build, "_stage", staged)
    results, errors = [], []

    def one():
        try:
            results.append(build.build_library(sources, "float"))
        except Exception as exc:  # noqa: BLE001 - the test reports whatever a build raised
            errors.append(exc)

    threads = [threading.Thread(target=one) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors, errors
    assert len(results) == 2 and results[0] == results[1]
    built = results[0]
    assert hashlib.sha256(built.read_bytes()).hexdigest() == (built.parent / (built.name + ".sha256")).read_text().strip()
    assert not [p.name for p in built.parent.iterdir() if p.name.startswith(".stage-")]  # no temporary file left


@pytest.mark.parametrize("damage", ["truncate", "garbage", "no-sha", "empty"])
def test_a_damaged_cached_library_is_rebuilt(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("BT_SEEK_C_CACHE", str(tmp_path / "cache"))
    sources = _sources()
    path = build.build_library(sources, "float")
    good = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(good[: len(good) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x7fELF garbage" * 10)
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        (path.parent / (path.name + ".sha256")).unlink()
    r = _run_c(tmp_path, dict(os.environ, BT_SEEK_C_CACHE=str(tmp_path / "cache")))
    assert r.returncode == 0, r.stderr
    assert hashlib.sha256(path.read_bytes()).hexdigest() == (path.parent / (path.name + ".sha256")).read_text().strip()


def _fake_cc(tmp_path, body: str) -> str:
    cc = tmp_path / "fakecc"
    cc.write_text("#!/bin/sh\n" + body + "\n")
    cc.chmod(0o755)
    return str(cc)


def test_the_key_follows_the_compilers_identity(tmp_path, monkeypatch):
    monkeypatch.setenv("BT_SEEK_C_CACHE", str(tmp_path / "cache"))
    sources = _sources()
    cc = _fake_cc(tmp_path, 'if [ "$1" = --version ]; then echo fake 1.0; exit 0; fi\nexec cc "$@"')
    first = build.library_path(sources, "float", [cc])
    build.compiler_identity.cache_clear()
    _fake_cc(tmp_path, 'if [ "$1" = --version ]; then echo fake 2.0; exit 0; fi\nexec cc "$@"')
    assert build.library_path(sources, "float", [cc]) != first  # same command line, another compiler


@pytest.mark.parametrize("body, needle", [
    ("exit 0", "exited with status 0 but wrote no library"),
    ("exit 1", "it exited with status 1 and printed nothing"),
    ("sleep 30", "did not finish in 1 s"),
])
def test_a_misbehaving_compiler_is_one_clear_line(tmp_path, body, needle):
    cc = _fake_cc(tmp_path, 'if [ "$1" = --version ]; then echo fake; exit 0; fi\n' + body)
    r = _run_c(tmp_path, _env(tmp_path, CC=cc, BT_SEEK_CC_TIMEOUT="1"))
    line = one_line(r, needle)
    assert "/tmp/bt-seek-c-" not in line  # no temporary file that no longer exists


# -- the C's fixed-width fields --------------------------------------------------------------------------------------

def _tree_file(tmp_path, text: str) -> Path:
    p = tmp_path / "t.yaml"
    p.write_text("version: 1\nname: t\nsensor: heat\nworld: sim\n" + text)
    return p


@pytest.mark.parametrize("tree, needles", [
    ("tree:\n  Retry:\n    num_failures: 2147483648\n    child: Settle\n",
     ["node 'Retry'", "parameter 'num_failures' is 2147483648", "from -1 to 2147483647"]),
    ("tree:\n  Repeat:\n    num_success: 99999999999999999999\n    child: Settle\n",
     ["parameter 'num_success' is 99999999999999999999"]),
    ("parameters: {lost_drop: 1.0e+308}\ntree:\n  Sequence:\n    children: [TakeOff, SignalLost]\n",
     ["parameter 'lost_drop' is 1e+308", "beyond the range of the drone's float"]),
])
def test_a_value_the_c_cannot_hold_is_refused_naming_node_and_parameter(tmp_path, tree, needles):
    path = _tree_file(tmp_path, tree)
    for fmt in ("c", "crazyflie-app"):
        r = bt_seek("export", path, "--format", fmt, "-o", tmp_path / fmt, cwd=tmp_path, env=_env(tmp_path))
        one_line(r, "cannot export to C", *needles)
        assert not (tmp_path / fmt).exists()
    one_line(bt_seek("run", path, "--engine", "c", "--no-record", "-q", cwd=tmp_path, env=_env(tmp_path)), *needles)


def test_a_large_state_and_many_children_fit_the_c(tmp_path):
    # window 20000 once wrapped the uint16_t leaf offsets onto other leaves' state: C declared at tick 3
    env = _env(tmp_path)
    ref = bt_seek("run", HEAT, "--set", "window=20000", "--max-time", "30", "--out", tmp_path / "r", "-q", "--no-rrd",
                  cwd=tmp_path, env=env)
    c = bt_seek("run", HEAT, "--engine", "c-double", "--set", "window=20000", "--max-time", "30", "--out",
                tmp_path / "c", "-q", "--no-rrd", cwd=tmp_path, env=env)
    assert ref.returncode == 0 and c.returncode == 0, ref.stderr + c.stderr
    rs, cs = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("r", "c"))
    assert rs["outcome"] == cs["outcome"] and rs["ticks"] == cs["ticks"] and rs["decisions"] == cs["decisions"]
    # 300 children (once a compiler error at 255) and 20 commands in one tick (once more than the C held)
    kids = "\n".join("        - Settle: {settle_time: 0}" for _ in range(300))
    path = _tree_file(tmp_path, f"tree:\n  Sequence:\n    memory: true\n    children:\n        - TakeOff\n{kids}\n"
                                "        - Land\n")
    out = {}
    for engine in ("reference", "c-double"):
        r = bt_seek("run", path, "--engine", engine, "--max-time", "20", "--out", tmp_path / engine, "-q", "--no-rrd",
                    cwd=tmp_path, env=env)
        assert r.returncode == 0, r.stderr
        out[engine] = (tmp_path / engine / "trajectory.csv").read_text()
    assert out["reference"] == out["c-double"]


def test_a_reading_beyond_floats_range_is_said_under_engine_c(tmp_path):
    # the float C would hold it as infinity and fly on where the reference declares
    env = _env(tmp_path)
    r = bt_seek("run", HEAT, "--engine", "c", "--set", "sensor.ambient=100", "--no-record", "-q", cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr  # an ordinary reading is fine
    from bt_seek.engines.c.host import load
    from bt_seek.engines.compiled import compile_tree
    from bt_seek.tree.builder import build_tree

    tf = load_tree_file(HEAT)
    built = build_tree(tf, registry())
    lib = load(compile_tree(built.root, "c"), tf.name, built.core["window"], built.followers, "float")
    state = lib.new_state(0)

    class Pose:
        x = y = z = yaw = 0.0

    with pytest.raises(BtSeekError, match=r"at 2.50 s the sensor read 1e\+39, beyond the range of a float.*c-double"):
        state.set_inputs(2.5, 1e39, True, {}, Pose(), False, True, None)
    state.set_inputs(2.5, 3e38, True, {}, Pose(), False, True, None)  # within range: taken


def test_the_onboard_setters_saturate_instead_of_wrapping():
    from bt_seek.engines.c.host import onboard_flight

    f = onboard_flight(load_tree_file(HEAT))
    f.set(sensor_timeout_ms=1e30, max_time_ms=-5.0)
    f.set(sensor_timeout_ms=float("nan"))  # NaN keeps the value it had

    class Head(ctypes.Structure):
        _fields_ = [("period_ms", ctypes.c_uint32), ("sensor_timeout_ms", ctypes.c_uint32),
                    ("max_time_ms", ctypes.c_uint32)]

    head = Head.from_buffer(f.buf)
    assert head.sensor_timeout_ms == 0xFFFFFFFF and head.max_time_ms == 0


def test_no_file_outside_the_output_after_the_hostile_exports(tmp_path):
    before = set(os.listdir(ROOT))
    path, _ = _hostile_tree(tmp_path, PAYLOAD, iter(lambda: PAYLOAD, None))
    r = bt_seek("export", path, "--format", "c", "-o", tmp_path / "out", cwd=tmp_path, env=_env(tmp_path))
    assert r.returncode == 0, r.stderr
    assert set(os.listdir(ROOT)) == before  # nothing beside the checkout
    assert set(os.listdir(tmp_path)) <= {"cache", "out", "t.yaml"}  # nothing beside the output


def test_a_window_beyond_what_an_int16_counts_builds_and_runs(tmp_path):
    """window 40,000 (MAX_C_WINDOW is 1,000,000): the runtime cleared the window with an int16_t, which never
    reached its end, and the C did not build (-Werror=type-limits)."""
    r = bt_seek("run", HEAT, "--engine", "c", "--set", "window=40000", "--max-time", "5", "--no-record", "-q",
                cwd=tmp_path, env=_env(tmp_path))
    assert r.returncode == 0, r.stderr
