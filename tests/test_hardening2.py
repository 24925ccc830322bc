"""Hardening, round 2 (#31): the faults a second attack found, each re-tried as a user or a peer would."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bt_seek import BtSeekError
from conftest import ROOT, TREES

HEAT = str(TREES / "heat.yaml")


def bt_seek(*args: str, cwd: Path | None = None, timeout: float = 300, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bt_seek", *args], capture_output=True, text=True, cwd=cwd or ROOT,
                          timeout=timeout, env=env)


def one_line(r: subprocess.CompletedProcess, *needles: str) -> str:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("bt-seek: error: "), (r.returncode, r.stderr)
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# -- 5. integers beyond Python's 4300 digits -----------------------------------------------------------------------

BIG = "9" * 5000


@pytest.mark.parametrize("make", [
    lambda d: ["validate", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nrun: {{max_time: {BIG}}}\ntree: TakeOff\n")],
    lambda d: ["show", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nparameters: {{window: {BIG}}}\ntree: TakeOff\n")],
    lambda d: ["export", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nrun: {{seed: {BIG}}}\ntree: TakeOff\n"),
               "--format", "xml"],
    lambda d: ["run", HEAT, "--set", f"run.seed={BIG}"],
    lambda d: ["run", HEAT, "--set", f"window={BIG}"],
    lambda d: ["sweep", HEAT, "--grid", f"window={BIG},3", "--out", str(d / "s")],
])
def test_an_integer_over_4300_digits_is_a_one_line_error_with_its_place(tmp_path, make):
    args = make(tmp_path)
    r = bt_seek(*args)
    assert r.returncode == 2 and "internal error" not in r.stderr, r.stderr
    if args[0] == "validate":  # validate lists each problem on standard output, at its place
        assert "t.yaml:3:17: a number of 5000 digits is too long to read" in r.stdout, r.stdout
    else:
        assert "a number of 5000 digits is too long to read" in one_line(r)


def _file(folder: Path, name: str, text: str) -> str:
    p = folder / name
    p.write_text(text)
    return str(p)


def test_an_xml_attribute_over_4300_digits_is_refused_at_its_place(tmp_path):
    p = _file(tmp_path, "t.xml", '<root BTCPP_format="4"><BehaviorTree ID="M"><Repeat num_cycles="' + BIG +
              '"><AlwaysSuccess/></Repeat></BehaviorTree></root>')
    r = bt_seek("validate", p)
    assert r.returncode == 2 and "internal error" not in r.stderr and "t.xml:1:" in r.stdout


# -- 9, 10. grids and runs that would never end --------------------------------------------------------------------

def test_a_grid_over_max_cells_is_refused_before_anything_runs(tmp_path):
    from bt_seek.sweep.grid import MAX_CELLS

    values = ",".join(str(k) for k in range(1, 101))
    r = bt_seek("sweep", HEAT, "--grid", f"window={values}", "--grid", f"settle_time={values}", "--out",
                str(tmp_path / "s"), timeout=60)
    one_line(r, "100 window x 100 settle_time make 10000 cells", f"at most {MAX_CELLS}")
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("sets, needle", [
    (["world.battery=0", "run.max_time=1e9"], "'run.max_time' = 1000000000.0 is above its maximum 86400.0"),
    (["run.tick_hz=1000", "run.max_time=86400"], "is 86400000 ticks; a run takes at most 2000000"),
])
def test_a_run_without_end_is_refused_before_it_starts(tmp_path, sets, needle):
    args = [a for s in sets for a in ("--set", s)]
    one_line(bt_seek("run", HEAT, *args, "--out", str(tmp_path / "r"), timeout=60), needle)
    assert not (tmp_path / "r").exists()


# -- 11. the smaller ones ------------------------------------------------------------------------------------------

def test_a_special_file_as_a_tree_file_names_itself():
    one_line(bt_seek("run", "/proc/self/mem", timeout=60), "/proc/self/mem: cannot read it")


def test_show_dot_replaces_a_file_only_with_force(tmp_path):
    dot = tmp_path / "t.dot"
    dot.write_text("mine")
    one_line(bt_seek("show", HEAT, "--dot", str(dot)), "exists; choose another name or pass --force")
    assert dot.read_text() == "mine"
    r = bt_seek("show", HEAT, "--dot", str(dot), "--force")
    assert r.returncode == 0 and dot.read_text().startswith("digraph")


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
    one_line(bt_seek("sweep", HEAT, "--episodes", "1", "--out", str(sweep)), "holds files but no sweep.json")
    (sweep / "episodes.jsonl").unlink()
    r = bt_seek("sweep", HEAT, "--episodes", "1", "--set", "run.max_time=2", "--out", str(sweep), "-q")
    assert r.returncode == 0, r.stderr
    (sweep / "episodes.jsonl").rename(tmp_path / "kept.jsonl")
    (sweep / "episodes.jsonl").symlink_to(precious)
    one_line(bt_seek("sweep", HEAT, "--episodes", "2", "--set", "run.max_time=2", "--out", str(sweep), "-q"),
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
        one_line(second, "another bt-seek sweep is writing this folder")
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    rows = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len({(r["cell"], r["episode"]) for r in rows}) == len(rows)  # no episode twice


# -- 8. a sweep worker killed mid-sweep ----------------------------------------------------------------------------

def _dies_the_first_time(marker: str, k: int) -> int:
    if not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return k * k


def _always_dies(k: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return k


def test_a_killed_worker_is_replaced_and_its_calls_run_again(tmp_path, capsys):
    from bt_seek.sweep.execution import pool_map

    marker = str(tmp_path / "died")
    out = sorted(pool_map(2, ((marker, k) for k in range(12)), _dies_the_first_time))
    assert out == [k * k for k in range(12)]  # each once, none lost
    assert "a sweep worker died (killed by a signal)" in capsys.readouterr().err


def test_workers_that_keep_dying_stop_the_sweep_with_one_line(tmp_path):
    from bt_seek.sweep.execution import POOL_RESTARTS, pool_map

    with pytest.raises(BtSeekError, match=f"sweep workers died {POOL_RESTARTS + 1} times .* the same command resumes"):
        list(pool_map(2, ((k,) for k in range(4)), _always_dies))


# -- 7. signals at every phase of run, sweep and report ------------------------------------------------------------

def _terminated_at(args: list[str], when: float, cwd: Path, after: Path | None = None) -> subprocess.CompletedProcess:
    """The command, sent SIGTERM ``when`` seconds after it started, or after ``after`` appeared (so the moment is
    in the command's own phases whatever the machine's load)."""
    p = subprocess.Popen([sys.executable, "-m", "bt_seek", *args], cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    if after is not None:
        deadline = time.monotonic() + 120
        while not after.exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
    time.sleep(when)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=120)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


@pytest.mark.parametrize("when", [0.0, 0.1, 0.3, 0.6, 0.9, 1.2, 1.6])
def test_sigterm_at_any_moment_of_a_run_leaves_a_whole_record_and_exits_130_or_0(tmp_path, when):
    out = tmp_path / "r"
    r = _terminated_at(["run", HEAT, "--max-time", "300", "--out", str(out), "--no-rrd"], when, tmp_path,
                       after=out / "trajectory.csv")  # from the loop's start to the record's end
    if r.returncode == 0:  # it had finished
        return
    if r.returncode == -signal.SIGTERM:  # Python's default, before bt-seek's own code ran (a slow start-up, loaded)
        assert not out.exists(), r.stderr  # so nothing had begun: the handler is in place before any output
        return
    assert r.returncode == 130 and r.stderr.strip().splitlines()[-1] == "bt-seek: interrupted", r.stderr
    if out.exists() and (out / "trajectory.csv").exists():
        names = {p.name for p in out.iterdir()}
        assert {"summary.json", "summary.png", "trajectory.csv"} <= names, names
        assert not [n for n in names if ".tmp" in n]
        json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("when", [0.6, 1.5, 3.0, 5.0])
def test_sigterm_at_any_moment_of_a_sweep_exits_130_with_one_line_and_no_temporary_files(tmp_path, when):
    out = tmp_path / "s"
    r = _terminated_at(["sweep", HEAT, "--episodes", "6", "--set", "run.max_time=40", "--out", str(out)], when,
                       tmp_path)
    if r.returncode == 0:
        return
    if r.returncode == -signal.SIGTERM:  # before bt-seek's own code ran: nothing begun
        assert not out.exists(), r.stderr
        return
    assert r.returncode == 130 and r.stderr.strip().splitlines()[-1] == "bt-seek: interrupted", r.stderr
    if out.exists():
        assert not [p for p in out.iterdir() if ".tmp" in p.name]


# -- 4. replay logs ------------------------------------------------------------------------------------------------

SEED_LIGHT = ROOT.parent / "shared" / "seed-data" / "light" / "trial1"


def _flight(tmp_path: Path) -> Path:
    """A small flight log in the authors' layout, made here (the seed data need not be beside the checkout)."""
    f = tmp_path / "base"
    f.mkdir()
    (f / "pos.csv").write_text("".join(f"{1000 + 10 * k},{0.5 + 0.001 * k},1.0,0.3\n" for k in range(3000)))
    (f / "range.csv").write_text("".join(f"{1000 + 50 * k},900,900,900,900\n" for k in range(600)))
    (f / "intensity.csv").write_text("".join(f"{1000 + 100 * k},{100 + k}\n" for k in range(300)))
    (f / "action.csv").write_text("".join(f"{2000 + 3000 * k}, {1 + k % 3}\n" for k in range(9)))
    return f


def _variant(base: Path, name: str, edit) -> Path:
    import shutil

    out = base.parent / name
    shutil.copytree(base, out)
    edit(out)
    return out


def _lines(path: Path, fn) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(fn(lines)))


REPLAY_FAULTS = {
    "fifo": (lambda d: ((d / "pos.csv").unlink(), os.mkfifo(d / "pos.csv")), "pos.csv: not a regular file"),
    "folder": (lambda d: ((d / "pos.csv").unlink(), (d / "pos.csv").mkdir()), "pos.csv: not a regular file"),
    "devzero": (lambda d: ((d / "intensity.csv").unlink(), (d / "intensity.csv").symlink_to("/dev/zero")),
                "intensity.csv: not a regular file"),
    "nan-action": (lambda d: _lines(d / "action.csv", lambda ls: ls[:2] + ["8000, nan\n"] + ls[3:]),
                   "action.csv: an action code on data line 3 is not a finite number"),
    "inf-action": (lambda d: _lines(d / "action.csv", lambda ls: ls[:2] + ["8000, inf\n"] + ls[3:]),
                   "action.csv: an action code on data line 3 is not a finite number"),
    "odd-code": (lambda d: _lines(d / "action.csv", lambda ls: ls[:2] + ["8000, 7\n"] + ls[3:]),
                 "action code 7 on data line 3 is not one of 1 (run)"),
    "nan-time": (lambda d: _lines(d / "pos.csv", lambda ls: ls[:5] + ["nan,1,1,0.3\n"] + ls[6:]),
                 "pos.csv:6: the time 'nan' is not a finite number"),
    "nan-pos": (lambda d: _lines(d / "pos.csv", lambda ls: ls[:5] + ["1050,nan,1,0.3\n"] + ls[6:]),
                "pos.csv: a position on data line 6 is not a finite number"),
    "reversed": (lambda d: _lines(d / "pos.csv", lambda ls: ls[::-1]), "pos.csv:2: the time 30980 ms goes back"),
    "all-equal": (lambda d: _lines(d / "pos.csv", lambda ls: [f"5,{x.split(',', 1)[1]}" for x in ls]),
                  "pos.csv: every line has the same time (5 ms)"),
    "far-action": (lambda d: _lines(d / "action.csv", lambda ls: ls + ["1e300, 1\n"]),
                   "action.csv: its times span 1e+297 s; a flight log holds at most 4200 s"),
    "bad-utf8": (lambda d: (d / "pos.csv").write_bytes((d / "pos.csv").read_bytes() + b"\xff\xfe,1,2,3\n"),
                 "pos.csv:3001: not UTF-8 text"),
    "long-field": (lambda d: _lines(d / "pos.csv", lambda ls: ls + ["1" * 131072 + ",1,2,3\n"]),
                   "pos.csv:3001: a field of over 64 characters"),
    "huge": (lambda d: (d / "pos.csv").open("a").truncate(65 * 1024 * 1024), "bytes; a flight log file is at most"),
}


@pytest.mark.parametrize("name", list(REPLAY_FAULTS))
def test_a_replay_log_that_is_hostile_is_a_one_line_error_naming_its_file_and_line(tmp_path, name):
    edit, needle = REPLAY_FAULTS[name]
    log = _variant(_flight(tmp_path), name, edit)
    t0 = time.monotonic()
    r = bt_seek("run", str(TREES / "paper-light.yaml"), "--world", "replay", "--set", f"world.log={log}",
                "--no-record", timeout=60)
    assert needle in one_line(r), r.stderr
    assert time.monotonic() - t0 < 30  # bounded: never a hang on a FIFO or a read of /dev/zero


def test_the_small_log_replays_and_a_trajectory_with_nan_or_backward_times_is_refused(tmp_path):
    r = bt_seek("run", str(TREES / "paper-light.yaml"), "--world", "replay", "--set",
                f"world.log={_flight(tmp_path)}", "--no-record", "-q", timeout=120)
    assert r.returncode == 0 and "replayed" in r.stdout, r.stderr
    rec = tmp_path / "rec"
    assert bt_seek("run", HEAT, "--max-time", "5", "--out", str(rec), "--no-rrd", "-q").returncode == 0
    rows = (rec / "trajectory.csv").read_text().splitlines(keepends=True)
    for k, (col, value, needle) in enumerate([(1, "nan", "trajectory.csv:6: t, x, y and z must be finite numbers"),
                                              (2, "inf", "trajectory.csv:6: t, x, y and z must be finite numbers"),
                                              (1, "0.0", "trajectory.csv:6: the time 0 s goes back (the row before: 0.3 s)")]):
        folder = tmp_path / f"t{k}"
        folder.mkdir()
        edited = list(rows)
        fields = edited[5].rstrip("\n").split(",")
        fields[col] = value
        edited[5] = ",".join(fields) + "\n"
        (folder / "trajectory.csv").write_text("".join(edited))
        r = bt_seek("run", HEAT, "--world", "replay", "--set", f"world.log={folder}", "--no-record", timeout=60)
        assert needle in one_line(r), r.stderr


def test_a_summary_never_holds_nan(tmp_path):
    from bt_seek.run.record import RunRecord

    rec = RunRecord(tmp_path / "r")
    rec.write_json("summary.json", {"path_length_m": float("nan"), "x": [float("inf"), 1.0], "y": {"z": -float("inf")}})
    assert json.loads((tmp_path / "r" / "summary.json").read_text()) == {"path_length_m": None, "x": [None, 1.0],
                                                                         "y": {"z": None}}


# -- 1. the CRTP peer's parameter space ----------------------------------------------------------------------------

def _peer():
    from bt_seek import SimClock
    from bt_seek_crazyflie.peer import peer_for_tree

    clock = SimClock()
    p = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
    p.test_clock = clock
    return p


def _setpoints() -> list[bytes]:
    """One setpoint of every type the peer takes, each a plausible one."""
    import struct

    from bt_seek_crazyflie import crtp

    h = crtp.header(crtp.COMMANDER_GENERIC, 0)
    return [bytes([h, crtp.SP_HOVER]) + struct.pack("<ffff", 0.2, 0.1, 10.0, 0.3),
            bytes([h, crtp.SP_VELOCITY_WORLD]) + struct.pack("<ffff", 0.1, 0.0, 0.0, 0.0),
            bytes([h, crtp.SP_ZDISTANCE]) + struct.pack("<ffff", 0.0, 0.0, 0.0, 0.3),
            bytes([h, crtp.SP_POSITION]) + struct.pack("<ffff", 0.5, 0.5, 0.3, 0.0),
            bytes([h, crtp.SP_STOP])]


def _values(ctype: str, limits):
    """A parameter's hostile values: its bounds and just beyond, NaN, the infinities, the extremes of its C type."""
    import struct

    if ctype == "float":
        near = [] if limits is None else [limits[0], limits[1], limits[0] - 1e-3, limits[1] + 1e-3]
        return near + [0.0, -1.0, 1e30, -1e30, float("nan"), float("inf"), float("-inf"), 3.4e38, -3.4e38, 1e-45]
    fmt = {"uint8_t": "B", "uint16_t": "H", "uint32_t": "I", "int8_t": "b", "int16_t": "h", "int32_t": "i"}[ctype]
    bits = struct.calcsize(fmt) * 8
    lo, hi = (0, 2 ** bits - 1) if fmt.isupper() else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    near = [] if limits is None else [int(limits[0]), int(limits[1]), int(limits[0]) - 1, int(limits[1]) + 1]
    return [v for v in near + [lo, hi, 0, 1] if lo <= v <= hi]


@pytest.mark.slow
def test_every_writable_parameter_at_its_bounds_nan_inf_and_extremes_then_every_setpoint_keeps_the_peer_bounded():
    import struct
    import tracemalloc

    from bt_seek_crazyflie import crtp

    peer = _peer()
    clock = peer.test_clock
    echo = bytes([crtp.header(crtp.LINKCTRL, crtp.LINK_ECHO)]) + b"ping"
    answered: list[bytes] = []
    sent = peer._send

    def capture(port, channel, payload):
        answered.append(bytes([port, channel]) + bytes(payload))
        return sent(port, channel, payload)

    peer._send = capture
    writable = [(i, p) for i, p in enumerate(peer._params) if not p.read_only]
    cases, worst, slowest = 0, 0.0, 0.0
    from bt_seek_crazyflie.peer import KEEP_SETPOINTS
    from bt_seek_crazyflie.peer.common import KEEP_EVENTS

    hover = _setpoints()[0]
    tracemalloc.start()  # before the fill, so what replaces the kept setpoints and events is counted both ways
    for _k in range(KEEP_SETPOINTS):  # fill what the peer keeps to its bounds first: from there memory is flat
        peer.handle(hover, CLIENT_ADDR)
    kalman = next(i for i, q in writable if q.full == "stabilizer.estimator")
    for _k in range(KEEP_EVENTS):
        peer.handle(bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), kalman & 0xFF, kalman >> 8, 2]), CLIENT_ADDR)
    base = None
    for round_ in range(2):  # the second round: memory must be where the first left it
        for index, p in writable:
            fmt = crtp.PARAM_TYPES[p.ctype][1]
            for value in _values(p.ctype, p.limits):
                before = p.value
                packet = bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), index & 0xFF, index >> 8]) + struct.pack(fmt, value)
                answered.clear()
                t1 = time.process_time()
                peer.handle(packet, CLIENT_ADDR)
                slowest = max(slowest, time.process_time() - t1)
                assert len(answered) == 1 and answered[0][2:4] == packet[1:3], (p.full, value)  # answered, always
                sent_value = struct.unpack(fmt, struct.pack(fmt, value))[0]  # what the packet carried (float32)
                ok = math.isfinite(sent_value) and (p.limits is None or p.limits[0] <= sent_value <= p.limits[1])
                assert p.value == (sent_value if ok else before), (p.full, value, p.value)
                for sp in _setpoints():
                    t0 = time.process_time()
                    for _ in range(5):
                        peer.handle(sp, CLIENT_ADDR)
                        clock.wait_until(clock.now() + 0.01)
                        peer.step(clock.now())
                    answered.clear()
                    t1 = time.process_time()
                    peer.handle(echo, CLIENT_ADDR)
                    slowest = max(slowest, time.process_time() - t1)
                    worst = max(worst, time.process_time() - t0)
                    assert answered, (p.full, value)  # the link still answers
                    cases += 1
                p.value = before
        size = tracemalloc.get_traced_memory()[0]
        if round_ == 0:
            base = size
    tracemalloc.stop()
    assert cases > 1000, cases
    assert worst < 0.5, worst  # five physics steps and an echo, each case (generous for a loaded machine)
    assert slowest < 0.05, slowest  # every packet answered within 50 ms of the peer's own time
    assert size < base + 500_000, (base, size)  # flat: the kept setpoints and events are bounded
    assert len(peer.setpoints) == KEEP_SETPOINTS and len(peer.events) <= KEEP_EVENTS + 10
    pose = peer.world.pose()
    assert all(map(math.isfinite, (pose.x, pose.y, pose.z, pose.yaw)))


CLIENT_ADDR = ("127.0.0.1", 40000)


def test_a_speed_limit_out_of_range_is_refused_and_the_drone_still_flies():
    import struct

    from bt_seek_crazyflie import crtp

    peer = _peer()
    clock = peer.test_clock
    index = next(i for i, p in enumerate(peer._params) if p.full == "posCtlPid.xVelMax")
    peer.handle(bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), index, 0]) + struct.pack("<f", -1e30), CLIENT_ADDR)
    assert peer.param("posCtlPid.xVelMax") == 1.0
    assert any(e.kind == "param refused" and "posCtlPid.xVelMax" in e.detail for e in peer.events)
    sps = _setpoints()
    t0 = time.process_time()
    for _ in range(300):  # 3 s: take off, then the position setpoint
        peer.handle(sps[0] if clock.now() < 1.5 else sps[3], CLIENT_ADDR)
        clock.wait_until(clock.now() + 0.01)
        peer.step(clock.now())
    assert time.process_time() - t0 < 20
    assert peer.take_offs == 1 and not peer.crashed


@pytest.mark.realtime
@pytest.mark.slow
def test_cflib_writing_an_absurd_speed_limit_does_not_lock_up_the_peer_and_the_heat_tree_flies_after():
    pytest.importorskip("cflib")
    import cflib.crtp

    from test_crazyflie import Peer, connect, crazyflie_tree, wait_for
    from bt_seek.run.runner import Runner

    cflib.crtp.init_drivers()
    peer = Peer()
    try:
        with connect(peer.uri) as scf:
            scf.wait_for_params()
            cf = scf.cf
            cf.param.set_value("posCtlPid.xVelMax", "-1e30")  # the reproduction
            assert wait_for(lambda: any(e.kind == "param refused" for e in peer.peer.events))
            assert peer.peer.param("posCtlPid.xVelMax") == 1.0
            t0 = time.monotonic()
            for _ in range(20):
                cf.commander.send_hover_setpoint(0.0, 0.0, 0.0, 0.3)
                time.sleep(0.05)
            cf.commander.send_position_setpoint(0.2, 0.0, 0.3, 0.0)
            time.sleep(0.3)
            cf.commander.send_stop_setpoint()
            assert time.monotonic() - t0 < 10
        summary = Runner(crazyflie_tree(peer.uri, extra=["run.max_time=6"])).run(catch_sigint=False).summary
        assert summary["ticks"] > 30 and summary["landed"], summary
    finally:
        peer.close()


# -- 3. a flood of Groot2 connections ------------------------------------------------------------------------------

def test_a_flood_of_groot2_connections_leaves_the_run_and_its_result_unchanged(tmp_path):
    """The issue's case: ``ulimit -n 1024`` and 1200 connections to the monitor's two ports while the run goes."""
    pytest.importorskip("zmq")
    import resource
    import socket

    from test_groot2 import free_ports

    port = free_ports()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < 4096:
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(4096, hard), hard))
    tree = str(TREES / "paper-heat.yaml")  # 100 Hz: a few seconds of wall time to flood
    out = tmp_path / "watched"
    cmd = f"ulimit -n 1024; exec {sys.executable} -m bt_seek run {tree} --groot2 {port} --out {out} --no-rrd"
    p = subprocess.Popen(["bash", "-c", cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    socks = []
    try:
        deadline = time.monotonic() + 60
        while not (out / "trajectory.csv").exists() and time.monotonic() < deadline:
            time.sleep(0.02)  # the run has begun
        while len(socks) < 1200 and p.poll() is None:
            s = socket.socket()
            s.settimeout(0.5)
            try:
                s.connect(("127.0.0.1", port + len(socks) % 2))
                socks.append(s)
            except OSError:
                s.close()
        flooded = p.poll() is None
        stdout, stderr = p.communicate(timeout=300)
    finally:
        for s in socks:
            s.close()
    assert flooded and len(socks) == 1200, len(socks)  # more connections than the run has files, while it ran
    assert p.returncode == 0 and "Traceback" not in stderr and "Too many open files" not in stderr, stderr
    plain = bt_seek("run", tree, "--out", str(tmp_path / "alone"), "--no-rrd")
    assert plain.returncode == 0 and stdout.replace(str(out), "X") == plain.stdout.replace(str(tmp_path / "alone"), "X")
    assert {"summary.json", "summary.png"} <= {f.name for f in out.iterdir()}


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


@pytest.mark.parametrize("when", [0.4, 0.8, 1.2])
def test_sigterm_during_a_report_exits_130_and_leaves_the_old_report_or_the_new_one_whole(tmp_path, when):
    out = tmp_path / "s"
    assert bt_seek("sweep", HEAT, "--episodes", "2", "--set", "run.max_time=2", "--out", str(out), "-q").returncode == 0
    before = (out / "report.md").read_text()
    r = _terminated_at(["report", str(out)], when, tmp_path)
    assert r.returncode in (0, 130, -signal.SIGTERM), r.stderr  # -15: before bt-seek's own code ran (checked below)
    if r.returncode == 130:
        assert r.stderr.strip().splitlines()[-1] == "bt-seek: interrupted", r.stderr
    assert (out / "report.md").read_text() == before  # the same sweep: the same table, whole
    assert not [p for p in out.iterdir() if ".tmp" in p.name]


@pytest.mark.realtime
@pytest.mark.slow
def test_cflib_writes_every_parameter_at_hostile_values_each_answered_and_the_heat_tree_flies_after():
    pytest.importorskip("cflib")
    import threading

    import cflib.crtp

    from test_crazyflie import Peer, connect, crazyflie_tree, wait_for
    from bt_seek.run.runner import Runner

    cflib.crtp.init_drivers()
    peer = Peer()
    latencies: list[float] = []
    try:
        with connect(peer.uri) as scf:
            scf.wait_for_params()
            cf = scf.cf
            writable = [p for p in peer.peer._params if not p.read_only]
            for p in writable:
                original = p.value
                got = threading.Event()
                cf.param.add_update_callback(group=p.group, name=p.name, cb=lambda name, value, got=got: got.set())
                if p.ctype == "float":
                    values = ["nan", "inf", "-inf", "1e30", "-1e30", "-1"]
                    if p.limits is not None:
                        values += [repr(p.limits[0]), repr(p.limits[1]), repr(p.limits[1] * 2 + 1)]
                else:
                    bits = {"uint8_t": 8, "uint16_t": 16, "uint32_t": 32}[p.ctype]
                    values = ["0", str(2 ** bits - 1)]
                for v in values:
                    got.clear()
                    t0 = time.monotonic()
                    cf.param.set_value(p.full, v)
                    assert got.wait(2.0), (p.full, v)  # answered
                    latencies.append(time.monotonic() - t0)
                    for _ in range(3):  # and setpoints of every kind after each
                        cf.commander.send_hover_setpoint(0.0, 0.0, 0.0, 0.3)
                        cf.commander.send_velocity_world_setpoint(0.1, 0.0, 0.0, 0.0)
                        cf.commander.send_position_setpoint(0.2, 0.0, 0.3, 0.0)
                        cf.commander.send_zdistance_setpoint(0.0, 0.0, 0.0, 0.3)
                got.clear()
                cf.param.set_value(p.full, repr(original) if p.ctype == "float" else str(int(original)))
                assert got.wait(2.0) and wait_for(lambda p=p, o=original: abs(p.value - o) <= 1e-6 * max(1.0, abs(o))), p.full
            cf.commander.send_stop_setpoint()
        latencies.sort()
        assert len(latencies) > 150
        assert latencies[len(latencies) // 2] < 0.05, latencies[len(latencies) // 2]  # the median within 50 ms
        summary = Runner(crazyflie_tree(peer.uri, extra=["run.max_time=6"])).run(catch_sigint=False).summary
        assert summary["ticks"] > 30 and summary["landed"], summary
    finally:
        peer.close()
