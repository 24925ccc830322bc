"""What bt-seek writes, written whole or not at all: outputs that cannot be written (read-only, full disk),
one writer per record folder, names that are not UTF-8, and symbolic links in place of outputs, never written
through."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bt_seek import BtSeekError
from bt_seek.run.record import RunRecord, check_writable, choose_record_dir, trajectory_rows
from conftest import ROOT, TREES
from helpers import bt_seek, one_line_error

HEAT = str(TREES / "heat.yaml")
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


# -- 3. outputs that cannot be written ------------------------------------------------------------------

@pytest.fixture
def traps(tmp_path):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop1").symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(tmp_path / "loop1")
    return tmp_path


@pytest.mark.parametrize("args, message", [
    (["run", "trees/heat.yaml", "--out", "{t}/afile/x"], "is a file, not a folder"),
    (["run", "trees/heat.yaml", "--out", "{t}/afile"], "is a file"),
    (["run", "trees/heat.yaml", "--out", "{t}/dangling"], "points nowhere or loops"),
    (["run", "trees/heat.yaml", "--out", "{t}/loop1"], "points nowhere or loops"),
    (["run", "trees/heat.yaml", "--no-record", "--rrd", "{t}/nodir/x.rrd"], "folder {t}/nodir does not exist"),
    (["export", "trees/heat.yaml", "--format", "xml", "-o", "{t}/nodir/x.xml"], "does not exist"),
    (["export", "trees/heat.yaml", "--format", "xml", "-o", "{t}/dangling"], "points nowhere"),
    (["show", "trees/heat.yaml", "--dot", "{t}/afile/x.dot"], "is not a folder"),
    (["sweep", "trees/heat.yaml", "--episodes", "1", "--out", "{t}/afile/s"], "is a file, not a folder"),
])
def test_outputs_that_cannot_be_written_are_input_errors(traps, args, message):
    before = sorted(p.name for p in traps.iterdir())
    r = bt_seek(*[a.format(t=traps) for a in args])
    one_line_error(r, message.format(t=traps))
    assert sorted(p.name for p in traps.iterdir()) == before


def _mount_tmpfs(path: Path, options: str) -> bool:
    path.mkdir()
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def mounted(tmp_path):
    made = []

    def mount(name: str, options: str) -> Path:
        p = tmp_path / name
        if not _mount_tmpfs(p, options):
            pytest.skip("needs a tmpfs mount (root in a container that allows it)")
        made.append(p)
        return p

    yield mount
    for p in made:
        subprocess.run(["umount", "-l", str(p)], capture_output=True)


def test_a_read_only_filesystem_is_an_input_error_before_any_work(mounted, tmp_path):
    ro = mounted("ro", "ro,size=1m")
    one_line_error(bt_seek("run", str(HEAT), "--out", str(ro / "x")), "read-only filesystem")
    one_line_error(bt_seek("run", str(HEAT), cwd=ro), "the record folder runs", "read-only filesystem")
    one_line_error(bt_seek("export", str(HEAT), "--format", "xml", "-o", str(ro / "x.xml")), "read-only filesystem")
    one_line_error(bt_seek("sweep", str(HEAT), "--episodes", "1", "--out", str(ro / "s")), "read-only filesystem")
    one_line_error(bt_seek("cfsim", str(HEAT), "--port", "0", "--duration", "0.1", "--out", str(ro / "p")),
                   "read-only filesystem")


def test_a_full_disk_leaves_whole_rows_and_a_replayable_record(mounted):
    small = mounted("small", "size=200k")
    r = bt_seek("run", str(HEAT), "--out", str(small / "r"), "--no-rrd", "--max-time", "400", "-q")
    line = one_line_error(r, "No space left on device", "whole rows")
    data = (small / "r" / "trajectory.csv").read_bytes()
    assert data.endswith(b"\n")
    notes: list[str] = []
    rows = list(trajectory_rows(small / "r", notes))
    assert rows and not notes and f"{len(rows)} whole rows" in line
    assert not list(small.glob("r/.*.tmp"))


def test_a_reader_skips_and_names_a_cut_last_row(tmp_path):
    out = tmp_path / "r"
    assert bt_seek("run", str(HEAT), "--out", str(out), "--max-time", "20", "--no-rrd").returncode == 0
    whole = (out / "trajectory.csv").read_bytes()
    (out / "trajectory.csv").write_bytes(whole[:-9])
    notes: list[str] = []
    rows = list(trajectory_rows(out, notes))
    assert len(rows) == whole.count(b"\n") - 2 and len(notes) == 1 and "a cut row" in notes[0]
    r = bt_seek("run", str(HEAT), "--world", "replay", "--log", str(out), "--no-record")
    assert r.returncode == 0 and "a cut row" in r.stderr, r.stderr


# -- 5. one writer per record -------------------------------------------------------------------------

def test_a_second_writer_of_a_record_folder_is_refused(tmp_path):
    first = RunRecord(tmp_path / "r")
    with pytest.raises(BtSeekError, match="another bt-seek run is writing this folder"):
        RunRecord(tmp_path / "r")
    with pytest.raises(BtSeekError, match="another bt-seek run is writing this folder"):
        RunRecord(tmp_path / "r", force=True)
    first.close()
    first.unlock()
    with pytest.raises(BtSeekError, match="another run has written into this folder"):
        RunRecord(tmp_path / "r")


def test_two_runs_into_one_folder_at_once_one_is_refused(tmp_path):
    exe = str(Path(sys.executable).with_name("bt-seek"))
    out = tmp_path / "R"
    procs = [subprocess.Popen([exe, "run", str(HEAT), "--out", str(out), "--max-time", "60", "--no-rrd", "-q"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    assert sorted(rc for _, _, rc in results) == [0, 2], results
    refused = next(err for _, err, rc in results if rc == 2)
    assert "another" in refused
    rows = list(trajectory_rows(out))
    ticks = [int(r["tick"]) for r in rows]
    assert ticks == sorted(ticks) and len(ticks) == len(set(ticks))
    assert json.loads((out / "summary.json").read_text())["ticks"] == len(rows)


def test_default_record_folders_are_claimed_exclusively(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a = choose_record_dir(None, "heat", 0, False)
    b = choose_record_dir(None, "heat", 0, False)
    assert a != b and a.is_dir() and b.is_dir()


def test_a_runs_folder_that_another_run_releases_meanwhile_is_made_again(tmp_path, monkeypatch):
    """Two runs started in one folder: the first made runs/, met bad input and released it (empty) between the
    second's look at runs/ and its mkdir. The second makes runs/ again instead of failing (a CI race, once)."""
    monkeypatch.chdir(tmp_path)
    Path("runs").mkdir()  # the other run's
    real_mkdir = Path.mkdir
    released = []

    def mkdir(self, *args, **kwargs):
        if self == Path("runs") / "heat-seed0" and not released:
            Path("runs").rmdir()  # the other run releases runs/ just now
            released.append(1)
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    got = choose_record_dir(None, "heat", 0, False)
    assert released and got == Path("runs") / "heat-seed0" and got.is_dir()


def test_check_writable_accepts_what_can_be_written(tmp_path):
    check_writable(tmp_path / "new" / "deeper", "--out", folder=True)
    check_writable(tmp_path / "x.xml", "-o")
    (tmp_path / "x.xml").write_text("old")
    check_writable(tmp_path / "x.xml", "-o")


# -- 6. names that are not UTF-8 ------------------------------------------------------------------------------------

def test_outputs_named_in_bytes_that_are_not_utf8_are_refused_and_a_tree_so_named_runs(tmp_path):
    work = os.fsencode(str(tmp_path))
    tree = os.path.join(work, b"n\xff.yaml")
    with open(tree, "wb") as f:
        f.write(Path(HEAT).read_bytes())
    exe = [sys.executable.encode(), b"-m", b"bt_seek"]
    for args, needle in (([b"--out", b"r\xff"], b"--out r\\xff: the path is not UTF-8 text"),
                         ([b"--rrd", b"x\xff.rrd", b"--no-record"], b"--rrd x\\xff.rrd: the path is not UTF-8 text")):
        r = subprocess.run(exe + [b"run", HEAT.encode(), b"--max-time", b"2", *args], capture_output=True, cwd=work,
                           timeout=120)
        assert r.returncode == 2 and needle in r.stderr and b"Traceback" not in r.stderr, r.stderr
        assert not os.path.exists(os.path.join(work, args[1]))
    r = subprocess.run(exe + [b"run", tree, b"--max-time", b"2"], capture_output=True, cwd=work, timeout=120)
    assert r.returncode == 0, r.stderr
    record = tmp_path / "runs" / "n_-seed0"
    assert (record / "recording.rrd").stat().st_size > 0 and json.loads((record / "summary.json").read_text())


# -- 2. symbolic links in place of outputs -------------------------------------------------------------------------

def test_no_output_is_written_through_a_symbolic_link(tmp_path):
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me")
    link = tmp_path / "link.rrd"
    link.symlink_to(precious)
    r = bt_seek("run", HEAT, "--max-time", "2", "--rrd", str(link), "--force", "--no-record")
    assert r.returncode == 0, r.stderr
    assert precious.read_text() == "keep me" and not link.is_symlink() and link.stat().st_size > 0
    sweep = tmp_path / "s"
    sweep.mkdir()
    (sweep / "episodes.jsonl").symlink_to(precious)
    one_line_error(bt_seek("sweep", HEAT, "--episodes", "1", "--out", str(sweep)), "holds files but no sweep.json")
    (sweep / "episodes.jsonl").unlink()
    r = bt_seek("sweep", HEAT, "--episodes", "1", "--set", "run.max_time=2", "--out", str(sweep), "-q")
    assert r.returncode == 0, r.stderr
    (sweep / "episodes.jsonl").rename(tmp_path / "kept.jsonl")
    (sweep / "episodes.jsonl").symlink_to(precious)
    one_line_error(bt_seek("sweep", HEAT, "--episodes", "2", "--set", "run.max_time=2", "--out", str(sweep), "-q"),
             "its episodes.jsonl is a symbolic link")
    (sweep / "episodes.jsonl").unlink()
    (tmp_path / "kept.jsonl").rename(sweep / "episodes.jsonl")
    (sweep / "report.png").unlink()
    (sweep / "report.png").symlink_to(precious)
    r = bt_seek("report", str(sweep))
    assert r.returncode == 0, r.stderr
    assert precious.read_text() == "keep me" and not (sweep / "report.png").is_symlink()
    assert not [p for p in sweep.iterdir() if ".tmp" in p.name]


def test_a_second_sweep_into_the_same_folder_at_once_is_refused(tmp_path):
    out = tmp_path / "s"
    first = subprocess.Popen([sys.executable, "-m", "bt_seek", "sweep", HEAT, "--episodes", "40", "--engine",
                              "reference", "--workers", "1", "--out", str(out), "-q"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "episodes.jsonl").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        second = bt_seek("sweep", HEAT, "--episodes", "40", "--engine", "reference", "--workers", "1", "--out",
                         str(out), "-q")
        one_line_error(second, "another bt-seek sweep is writing this folder")
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    rows = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len({(r["cell"], r["episode"]) for r in rows}) == len(rows)  # no episode twice


# -- every output replaced by a symbolic link -------------------------------------------------------------------

LINKED_OUTPUTS = [  # (command, the output replaced by a link to a precious file)
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/trajectory.csv"),
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/summary.json"),
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/summary.png"),
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/scene.json"),
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/tree.yaml"),
    (lambda d: ["run", HEAT, "--max-time", "2", "--out", str(d / "rec"), "--force"], "rec/recording.rrd"),
    (lambda d: ["export", HEAT, "--format", "xml", "-o", str(d / "out.xml"), "--force"], "out.xml"),
    (lambda d: ["models", "-o", str(d / "models.xml"), "--force"], "models.xml"),
    (lambda d: ["show", HEAT, "--dot", str(d / "t.dot"), "--force"], "t.dot"),
    (lambda d: ["report", str(d / "s")], "s/report.md"),
    (lambda d: ["report", str(d / "s")], "s/report.png"),
    (lambda d: ["sweep", HEAT, "--episodes", "2", "--set", "run.max_time=2", "--out", str(d / "s"), "-q"], "s/sweep.json"),
]


@pytest.mark.parametrize("k", range(len(LINKED_OUTPUTS)), ids=[o[1] for o in LINKED_OUTPUTS])
def test_every_output_replaces_a_symbolic_link_and_never_writes_through_it(tmp_path, k):
    make, rel = LINKED_OUTPUTS[k]
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me")
    if rel.startswith("rec/"):
        assert bt_seek("run", HEAT, "--max-time", "2", "--out", str(tmp_path / "rec"), "-q").returncode == 0
    if rel.startswith("s/"):
        assert bt_seek("sweep", HEAT, "--episodes", "1", "--set", "run.max_time=2", "--out", str(tmp_path / "s"),
                       "-q").returncode == 0
    target = tmp_path / rel
    target.unlink(missing_ok=True)
    target.symlink_to(precious)
    r = bt_seek(*make(tmp_path))
    assert precious.read_text() == "keep me", r.stderr  # never written through
    if r.returncode == 0:
        assert not target.is_symlink() and target.exists()  # replaced by the real output
    else:
        assert r.returncode == 2 and "symbolic link" in r.stderr, r.stderr  # or refused in one line
