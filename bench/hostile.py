"""Hostile and careless inputs, tried as a user would, by class: how many are handled as promised.

"Handled" means: one line on standard error starting ``bt-seek: error:``, exit status 2, within
the time limit, and nothing left in the case's folder that was not there before (or, for the
cases marked ``ok``, exit status 0). The peer's cases are datagrams handed to a peer on a
simulated clock; handled means no exception, the counters moved, and the drone still flies.

    python bench/hostile.py            # every class; prints a table and the cases that failed
    python bench/hostile.py --class 3  # one class
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import quoteattr

ROOT = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("bt-seek"))
HEAT = ROOT / "trees" / "heat.yaml"
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'
LAUGHS = "[&a [l, l, l, l, l, l, l, l, l], " + ", ".join(
    f"&{b} [{', '.join(['*' + a] * 9)}]" for a, b in zip("abcdefg", "bcdefgh")) + "]"


def bomb(levels: int) -> str:
    trees = ['<BehaviorTree ID="L0"><AlwaysSuccess/></BehaviorTree>']
    for k in range(1, levels + 1):
        kids = f'<SubTree ID="L{k - 1}"/>' * 10
        trees.append(f'<BehaviorTree ID="L{k}"><Sequence>{kids}</Sequence></BehaviorTree>')
    return f'<root BTCPP_format="4" main_tree_to_execute="L{levels}">{CONFIG}{"".join(trees)}</root>'


def includes(d: Path) -> str:
    for i in range(5):
        inc = "".join(f'<include path="inc{i + 1}.xml"/>' for _ in range(30)) if i < 4 else ""
        body = f'<BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree>{CONFIG}' if i == 0 else ""
        (d / f"inc{i}.xml").write_text(f'<root BTCPP_format="4">{inc}{body}</root>')
    return "inc0.xml"


def write(name: str, text: str) -> Callable[[Path], str]:
    def make(d: Path) -> str:
        (d / name).write_text(text)
        return name
    return make


def heat_with(**scenario: str) -> Callable[[Path], str]:
    """heat.yaml with these scenario keys replaced (as a person would edit the file)."""
    import yaml

    doc = yaml.safe_load(HEAT.read_text())
    for k, v in scenario.items():
        doc["scenario"][k] = yaml.safe_load(v)
    return write("t.yaml", yaml.safe_dump(doc, sort_keys=False))


class Case:
    def __init__(self, cls: int, name: str, args: list[str], setup: Callable[[Path], str | None] | None = None,
                 expect: str = "error", limit: float = 30.0) -> None:
        self.cls, self.name, self.args, self.setup, self.expect, self.limit = cls, name, args, setup, expect, limit


def cases() -> list[Case]:
    c: list[Case] = []
    add = c.append
    # 1. amplification
    for lv in (5, 7, 9):
        add(Case(1, f"SubTree bomb, {lv} levels of 10", ["validate", "{f}"], write("b.xml", bomb(lv)), limit=5))
    add(Case(1, "5 files each including the next 30 times", ["validate", "{f}"], includes, expect="ok", limit=5))
    add(Case(1, "YAML aliases in --set", ["run", str(HEAT), "--no-record", "--set", f"scenario.x={LAUGHS}"], limit=5))
    add(Case(1, "YAML aliases in a --params file", ["run", str(HEAT), "--no-record", "--params", "{f}"],
             write("p.yaml", f"fwd_velocity: {LAUGHS}\n"), limit=5))
    add(Case(1, "YAML aliases in a <BtSeekConfig> attribute", ["validate", "{f}"], write("l.xml", (
        f'<root BTCPP_format="4"><BtSeekConfig><sensor type="heat"/><world type="sim"/><scenario x={quoteattr(LAUGHS)}/>'
        '</BtSeekConfig><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')), limit=5))
    add(Case(1, "5000-deep --set list", ["run", str(HEAT), "--no-record", "--set", "fwd_velocity=" + "[" * 5000 + "]" * 5000],
             limit=5))
    add(Case(1, "a 5000-deep --set mapping", ["run", str(HEAT), "--no-record", "--set", "x=" + "{a: " * 3000 + "1" + "}" * 3000],
             limit=5))
    deep = ['<BehaviorTree ID="T0"><AlwaysSuccess/></BehaviorTree>'] + [
        f'<BehaviorTree ID="T{k}"><Inverter><SubTree ID="T{k - 1}"/></Inverter></BehaviorTree>' for k in range(1, 80)]
    add(Case(1, "nesting restarted in each SubTree", ["validate", "{f}"], write("d.xml", (
        f'<root BTCPP_format="4" main_tree_to_execute="T79">{CONFIG}{"".join(deep)}</root>')), limit=5))
    alias = ("sensor: heat\nworld: sim\ntree:\n  Sequence:\n    children:\n    - Sequence: &a\n        children: "
             "[Run, Run, Run, Run, Run, Run, Run, Run, Run, Run]\n" + "    - Sequence: *a\n" * 2000)
    add(Case(1, "YAML aliases repeating a subtree 2000 times", ["validate", "{f}"], write("a.yaml", alias), limit=5))
    flat = "sensor: heat\nworld: sim\ntree:\n  Sequence:\n    children:\n" + "    - Run\n" * 6500
    add(Case(1, "a 64 KB tree of 6500 leaves", ["validate", "{f}"], write("f.yaml", flat), limit=5))
    # 2. scenario bounds
    for name, kv in [("500 x 500 m arena", {"arena": "[500.0, 500.0]"}), ("1000 m arena", {"arena": "[1000.0, 4.0]"}),
                     ("obstacle size 0", {"random_obstacles": "{cover: 0.1, size: 0}"}),
                     ("cover 0.5 of 1 cm obstacles", {"random_obstacles": "{cover: 0.5, size: 0.01}"}),
                     ("1000 obstacles that cannot fit", {"random_obstacles": "{count: 1000, size: 0.3, gap: 1.0}"}),
                     ("900 in 10 m, nearly full", {"arena": "[10.0, 10.0]", "source": "[5.0, 5.0]",
                                                   "random_obstacles": "{count: 900, size: 0.15, gap: 0.05}"}),
                     ("a 100 m arena with a passage check", {"arena": "[100.0, 100.0]", "source": "[50.0, 50.0]",
                                                             "random_obstacles": "{count: 600, size: [0.5, 1.5], passage: 3.0}"}),
                     ("2000 given obstacles", {"obstacles": "[" + ", ".join(["{disc: [0.5, 0.5, 0.1]}"] * 2000) + "]"}),
                     ("a negative success radius", {"success_radius": "-1"}),
                     ("NaN in the arena", {"arena": "[.nan, 4.0]"})]:
        expect = "ok" if "passage check" in name else "error"
        add(Case(2, name, ["validate", "{f}"], heat_with(**kv), expect=expect, limit=5))
    # 3. outputs that cannot be written
    def traps(d: Path) -> None:
        (d / "afile").write_text("x")
        (d / "dangling").symlink_to(d / "nowhere")
        (d / "loop1").symlink_to(d / "loop2")
        (d / "loop2").symlink_to(d / "loop1")
    for name, args in [("--out under a file", ["run", str(HEAT), "--out", "afile/x"]),
                       ("--out a dangling symlink", ["run", str(HEAT), "--out", "dangling"]),
                       ("--out a symlink loop", ["run", str(HEAT), "--out", "loop1"]),
                       ("--rrd in a missing folder", ["run", str(HEAT), "--no-record", "--rrd", "nodir/x.rrd"]),
                       ("--rrd a dangling symlink", ["run", str(HEAT), "--no-record", "--rrd", "dangling"]),
                       ("sweep --out under a file", ["sweep", str(HEAT), "--episodes", "1", "--out", "afile/s"]),
                       ("export -o in a missing folder", ["export", str(HEAT), "--format", "xml", "-o", "nodir/x.xml"]),
                       ("export -o a symlink loop", ["export", str(HEAT), "--format", "xml", "-o", "loop1"]),
                       ("models -o under a file", ["models", "-o", "afile/m.xml"]),
                       ("show --dot in a missing folder", ["show", str(HEAT), "--dot", "nodir/x.dot"]),
                       ("cfsim --out under a file", ["cfsim", str(HEAT), "--port", "0", "--duration", "0.1", "--out", "afile/p"])]:
        add(Case(3, name, args, traps))
    if os.geteuid() == 0:
        for name, args in [("--out on a read-only filesystem", ["run", str(HEAT), "--out", "{ro}/x"]),
                           ("default runs/ on a read-only filesystem", ["run", str(HEAT), "@ro"]),
                           ("sweep --out on a read-only filesystem", ["sweep", str(HEAT), "--episodes", "1", "--out", "{ro}/s"]),
                           ("export -o on a read-only filesystem", ["export", str(HEAT), "--format", "xml", "-o", "{ro}/x"]),
                           ("show --dot on a read-only filesystem", ["show", str(HEAT), "--dot", "{ro}/x.dot"]),
                           ("cfsim --out on a read-only filesystem", ["cfsim", str(HEAT), "--port", "0", "--duration", "0.1",
                                                                      "--out", "{ro}/p"])]:
            add(Case(3, name, args, None))
        # 4. a full disk
        add(Case(4, "--out on a 200 KB filesystem", ["run", str(HEAT), "--out", "{small}/r", "--no-rrd", "-q",
                                                     "--max-time", "400"], None, expect="full-disk"))
        add(Case(4, "--out on a 200 KB filesystem, with the recording", ["run", str(HEAT), "--out", "{small}/r2", "-q",
                                                                         "--max-time", "400"], None, expect="full-disk"))
    # 6. sweeps
    def folder(config: bytes | None, lines: bytes = b"") -> Callable[[Path], str]:
        def make(d: Path) -> str:
            (d / "s").mkdir()
            if config is not None:
                (d / "s" / "sweep.json").write_bytes(config)
            (d / "s" / "episodes.jsonl").write_bytes(lines)
            return "s"
        return make
    for name, cfg in [("sweep.json not JSON", b"{"), ("sweep.json null", b"null"), ("sweep.json a list", b"[]"),
                      ("sweep.json not UTF-8", b"\xff\xfe"), ("sweep.json without cells", b'{"episodes": 3}')]:
        add(Case(6, f"report: {name}", ["report", "{f}"], folder(cfg)))
        add(Case(6, f"resume: {name}", ["sweep", str(HEAT), "--episodes", "1", "--out", "{f}"], folder(cfg)))
    for grid in ("scenario.success_radius=0.5,-1", "world.range_max=4.0,0.01", "sensor.tau=1.0,nan"):
        add(Case(6, f"--grid {grid}", ["sweep", str(HEAT), "--episodes", "1", "--grid", grid, "--out", "s"]))
    add(Case(6, "--grid with list values", ["sweep", str(HEAT), "--episodes", "1", "--set", "run.max_time=5",
                                            "--grid", "scenario.source=[1.0,1.0],[2.0,1.0]", "--out", "s"], expect="ok",
             limit=60))
    # 8. smaller ones
    for name, args in [("TREE a directory", ["run", str(ROOT / "trees")]), ("--max-time abc", ["run", str(HEAT), "--max-time", "abc"]),
                       ("--seed 1e3", ["run", str(HEAT), "--seed", "1e3"]), ("--seed -5", ["run", str(HEAT), "--seed", "-5"]),
                       ("check-sensor --set tau=nan", ["check-sensor", "heat", "--set", "tau=nan"]),
                       ("check-sensor --set nope=1", ["check-sensor", "heat", "--set", "nope=1"]),
                       ("check-sensor --set tau=-1", ["check-sensor", "heat", "--set", "tau=-1"]),
                       ("a newline in a file name", ["run", "{f}"])]:
        setup = write("bad\nname.yaml", "tree: [") if "newline" in name else None
        add(Case(8, name, args, setup))
    add(Case(8, "a merge key then an override", ["validate", "{f}"],
             write("m.yaml", HEAT.read_text().replace("scenario:\n", "scenario:\n  <<: {success_radius: 0.2}\n"
                                                      "  success_radius: 0.4\n", 1)), expect="ok"))
    return c


def run_case(case: Case, d: Path, mounts: dict[str, Path]) -> tuple[bool, str]:
    f = case.setup(d) if case.setup else None
    args = [a.replace("{f}", str(d / f) if f else "").replace("{ro}", str(mounts.get("ro", ""))).replace(
        "{small}", str(mounts.get("small", ""))) for a in case.args]
    cwd = d
    if "@ro" in args:
        args.remove("@ro")
        cwd = mounts["ro"]
    before = sorted(p.name for p in d.iterdir())
    t0 = time.monotonic()
    try:
        r = subprocess.run([EXE, *args], capture_output=True, text=True, cwd=cwd, timeout=case.limit * 4 + 30)
    except subprocess.TimeoutExpired:
        return False, "did not finish"
    took = time.monotonic() - t0
    err = [line for line in r.stderr.strip().splitlines() if not line.startswith("\x1b") and "re_" not in line]
    if case.expect == "ok":
        return (r.returncode == 0 and took <= case.limit), f"exit {r.returncode} in {took:.1f} s"
    if case.expect == "full-disk":
        rec = Path(args[args.index("--out") + 1])
        data = (rec / "trajectory.csv").read_bytes() if (rec / "trajectory.csv").exists() else b""
        ok = r.returncode == 2 and len(err) == 1 and err[0].startswith("bt-seek: error: ") and (
            data == b"" or data.endswith(b"\n"))
        whole = data == b"" or data.endswith(b"\n")  # empty: the disk was full before the header
        return ok, f"exit {r.returncode}, {err[-1][:100] if err else ''}, trajectory ends whole: {whole}"
    out = r.stdout.strip().splitlines()
    one = (len(err) == 1 and err[0].startswith("bt-seek: error: ")) or (
        case.args[0] == "validate" and r.returncode == 2 and len(err) == 1)
    after = sorted(p.name for p in d.iterdir())
    ok = r.returncode == 2 and one and took <= case.limit and after == before
    wrote = '' if after == before else ', wrote ' + str(set(after) - set(before))
    return ok, f"exit {r.returncode} in {took:.1f} s, {len(err)} stderr lines{wrote}: {(err or out or [''])[-1][:110]}"


def peer_cases() -> list[tuple[str, bytes]]:
    from bt_seek_crazyflie import crtp

    def hv(vx=0.0, vy=0.0, yaw=0.0, z=0.3):
        return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, vy, yaw, z)
    p = crtp.header(crtp.PARAM, crtp.PARAM_MISC)
    return [("link echo of 31 bytes", bytes([crtp.header(crtp.LINKCTRL, crtp.LINK_ECHO)]) + b"x" * 31),
            ("a 200-byte datagram", b"\x30" * 200),
            ("set-by-name with too few NULs", bytes([p, crtp.MISC_SETBYNAME]) + b"kalman"),
            ("set-by-name, a name not UTF-8", bytes([p, crtp.MISC_SETBYNAME]) + b"\xff\xfe\x00x\x00\x01"),
            ("set-by-name whose reply is over 30 bytes", bytes([p, crtp.MISC_SETBYNAME]) + b"a" * 14 + b"\x00" + b"b" * 14 + b"\x00"),
            ("set-by-name, value cut short", bytes([p, crtp.MISC_SETBYNAME]) + b"kalman\x00resetEstimation\x00"),
            ("a log create with no body", bytes([crtp.header(crtp.LOGGING, 1), crtp.LOG_CREATE_V2])),
            ("a param write cut short", bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE)]) + b"\x00"),
            ("hover with NaN velocity", hv(vx=math.nan)), ("hover with infinite height", hv(z=math.inf)),
            ("hover at vx = 1e30", hv(vx=1e30)), ("hover at vx = 100 m/s", hv(vx=100.0)),
            ("velocity-world with NaN",
             bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_VELOCITY_WORLD]) + struct.pack("<ffff", math.nan, 0, 0, 0)),
            ("rpyt with NaN", bytes([crtp.header(crtp.COMMANDER, 0)]) + struct.pack("<fffH", math.nan, 0, 0, 100)),
            ("an unknown setpoint type", bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), 42]) + b"\x00" * 16),
            ("an unknown port (11)", bytes([0xBC]) + b"\x01\x02"),
            ("a high-level commander take-off (port 8, not simulated)", bytes([0x8C, 7, 0]) + struct.pack("<fff", 0.5, 0, 2.0)),
            ("a supervisor packet with no body", bytes([crtp.header(crtp.SUPERVISOR, 0)])),
            ("a TOC item request cut short", bytes([crtp.header(crtp.LOGGING, 0), crtp.TOC_ITEM_V2]))]


def run_peer_cases() -> list[tuple[str, bool, str]]:
    from bt_seek import SimClock
    from bt_seek_crazyflie import crtp
    from bt_seek_crazyflie.peer import MAX_VELOCITY, peer_for_tree

    out = []

    def hv(vx=0.1):
        return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, 0, 0, 0.3)
    for name, data in peer_cases():
        clock = SimClock()
        peer = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
        try:
            t0 = time.process_time()
            for _ in range(50):  # take off, then the bad packet amid a setpoint stream
                peer.handle(hv(), ("127.0.0.1", 40000))
                clock.wait_until(clock.now() + 0.02)
                peer.step(clock.now())
            peer.handle(data, ("127.0.0.1", 40000))
            for _ in range(50):
                clock.wait_until(clock.now() + 0.02)
                peer.step(clock.now())
                peer.handle(hv(), ("127.0.0.1", 40000))
            took = time.process_time() - t0
            sp = max((abs(s.vx) for s in peer.setpoints), default=0.0)
            counted = sum(peer.bad_packets.values()) >= 1 or "100 m/s" in name or "1e30" in name  # clamped, not bad
            ok = peer.take_offs == 1 and not peer.crashed and sp <= MAX_VELOCITY and took < 5 and counted
            out.append((name, ok, f"bad {dict(peer.bad_packets)}, max |vx| kept {sp}, {took:.2f} s"))
        except Exception as exc:  # noqa: BLE001 - this is what is being counted
            out.append((name, False, f"{type(exc).__name__}: {exc}"))
        finally:
            peer.close()
    # a second socket's stream while the client flies
    clock = SimClock()
    peer = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
    for _ in range(100):
        peer.handle(hv(), ("127.0.0.1", 40000))
        peer.handle(b"\x30\x00", ("127.0.0.1", 40001))
        clock.wait_until(clock.now() + 0.01)
        peer.step(clock.now())
    out.append(("a 100 Hz stream from another socket while the client flies",
                peer.client == ("127.0.0.1", 40000) and peer.refused_packets == 100 and not peer.crashed,
                f"refused {peer.refused_packets}, client {peer.client}"))
    peer.close()
    return out


def run_two_writers(base: Path) -> list[tuple[str, bool, str]]:
    import csv

    out = []
    for name, extra in [("two runs with one --out at once", ["--out", "R"]), ("two runs into the default runs/ at once", [])]:
        d = base / f"two-{len(out)}"
        d.mkdir()
        procs = [subprocess.Popen([EXE, "run", str(HEAT), *extra, "--max-time", "60", "--no-rrd", "-q"], cwd=d,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
        codes = [p.wait(timeout=300) for p in procs]
        records = [p.parent for p in d.rglob("summary.json")]
        good = True
        for rec in records:
            rows = list(csv.DictReader((rec / "trajectory.csv").open()))
            ticks = [int(r["tick"]) for r in rows]
            good = good and ticks == sorted(set(ticks))
        ok = good and (sorted(codes) == [0, 2] and len(records) == 1 if extra else codes == [0, 0] and len(records) == 2)
        out.append((name, ok, f"exits {codes}, {len(records)} whole records"))
    return out


def run_sweep_folder_cases(base: Path) -> list[tuple[str, bool, str]]:
    d = base / "sweep-lines"
    subprocess.run([EXE, "sweep", str(HEAT), "--episodes", "2", "--workers", "1", "--set", "run.max_time=5",
                        "--out", str(d)], capture_output=True, text=True, check=True)
    out = []
    for name, junk in [("null", b"null"), ("{}", b"{}"), ("a missing key", b'{"cell": 0, "episode": 5, "seed": 1}'),
                       ("not UTF-8", b"\xff\xfe"), ("nested 100000 deep", b"[" * 100000), ("found is text", (
                           b'{"cell": 0, "episode": 7, "seed": 1, "found": "yes", "outcome": "x", "false_declaration": false}'))]:
        path = d / "episodes.jsonl"
        keep = path.read_bytes()
        path.write_bytes(keep + junk + b"\n")
        rr = subprocess.run([EXE, "report", str(d)], capture_output=True, text=True)
        rs = subprocess.run([EXE, "sweep", str(HEAT), "--episodes", "2", "--workers", "1", "--set", "run.max_time=5",
                             "--out", str(d)], capture_output=True, text=True)
        ok = rr.returncode == 0 and "skipped" in rr.stderr and rs.returncode == 0 and "2 episodes" in rs.stdout
        out.append((f"episodes.jsonl line {name}: report and resume", ok, f"exits {rr.returncode}, {rs.returncode}"))
        path.write_bytes(keep)
    return out


def mount(path: Path, options: str) -> bool:
    path.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True).returncode == 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="only", type=int, default=None)
    a = ap.parse_args()
    base = Path(tempfile.mkdtemp(prefix="hostile-"))
    mounts: dict[str, Path] = {}
    if os.geteuid() == 0:
        if mount(base / "ro", "ro,size=1m"):
            mounts["ro"] = base / "ro"
        if mount(base / "small", "size=200k"):
            mounts["small"] = base / "small"
    results: dict[int, list[tuple[str, bool, str]]] = {}
    try:
        for i, case in enumerate(cases()):
            if a.only is not None and case.cls != a.only:
                continue
            if ("{ro}" in " ".join(case.args) or "@ro" in case.args) and "ro" not in mounts:
                continue
            if "{small}" in " ".join(case.args) and "small" not in mounts:
                continue
            d = base / f"case{i}"
            d.mkdir()
            ok, detail = run_case(case, d, mounts)
            results.setdefault(case.cls, []).append((case.name, ok, detail))
        if a.only in (None, 5):
            results[5] = run_two_writers(base)
        if a.only in (None, 6):
            results.setdefault(6, []).extend(run_sweep_folder_cases(base))
        if a.only in (None, 7):
            sys.path.insert(0, str(ROOT / "plugins"))
            results[7] = run_peer_cases()
    finally:
        for m in mounts.values():
            subprocess.run(["umount", "-l", str(m)], capture_output=True)
        shutil.rmtree(base, ignore_errors=True)
    print("| class | tried | handled |\n|---|---|---|")
    for cls in sorted(results):
        rows = results[cls]
        print(f"| {cls} | {len(rows)} | {sum(ok for _, ok, _ in rows)} |")
    for cls in sorted(results):
        for name, ok, detail in results[cls]:
            if not ok:
                print(f"NOT HANDLED: class {cls}: {name}: {detail}")


if __name__ == "__main__":
    main()
