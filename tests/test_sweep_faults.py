"""Sweeps under faults: malformed and corrupt sweep files, grids that cannot run, signals at every phase of a
run, a sweep and a report, workers killed mid-sweep."""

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
from conftest import TREES, alive
from helpers import bt_seek, one_line_error

HEAT = str(TREES / "heat.yaml")
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


# -- 6. sweeps -----------------------------------------------------------------------------------------

def sweep(out: Path, *extra: str, episodes: int = 2, timeout: float = 300) -> subprocess.CompletedProcess:
    return bt_seek("sweep", str(HEAT), "--episodes", str(episodes), "--workers", "1", "--out", str(out),
                   "--set", "run.max_time=5", *extra, timeout=timeout)


def test_malformed_episode_lines_are_skipped_and_named(tmp_path):
    out = tmp_path / "s"
    assert sweep(out).returncode == 0
    path = out / "episodes.jsonl"
    good = path.read_bytes()
    path.write_bytes(good + b"null\n{}\n{\"cell\": 0}\n\xff\xfe\n" + b"[" * 100000 + b"\n")
    r = bt_seek("report", str(out))
    assert r.returncode == 0, r.stderr
    warnings = [w for w in r.stderr.splitlines() if "skipped" in w]
    assert len(warnings) == 5 and all(w.startswith("bt-seek: warning: ") for w in warnings)
    r = sweep(out)  # resume: the malformed lines are not episodes; nothing reruns
    assert r.returncode == 0 and "2 episodes" in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("text", [b"", b"{", b"null", b"[]", b'{"cells": 3, "episodes": 1}', b"\xff"])
def test_a_corrupt_sweep_json_is_an_input_error(tmp_path, text):
    out = tmp_path / "s"
    out.mkdir()
    (out / "sweep.json").write_bytes(text)
    one_line_error(bt_seek("report", str(out)), "sweep.json: not a sweep's configuration")
    one_line_error(sweep(out), "sweep.json: not a sweep's configuration")


@pytest.mark.parametrize("grid", ["scenario.success_radius=0.5,-1", "world.range_max=4.0,0.01"])
def test_a_grid_with_an_invalid_cell_writes_nothing(tmp_path, grid):
    out = tmp_path / "s"
    one_line_error(sweep(out, "--grid", grid), "--grid cell")
    assert not out.exists()


def test_grid_values_may_be_lists(tmp_path):
    from bt_seek.sweep import parse_grid

    cells = parse_grid(["scenario.source=[1.0,1.0],[2.0,1.0]", "fwd_velocity=0.2,0.3"])
    assert [c.settings for c in cells][:2] == [(("scenario.source", [1.0, 1.0]), ("fwd_velocity", 0.2)),
                                               (("scenario.source", [1.0, 1.0]), ("fwd_velocity", 0.3))]
    with pytest.raises(BtSeekError, match="unclosed bracket"):
        parse_grid(["scenario.source=[1.0,1.0"])


def test_a_resumed_sweep_with_fewer_episodes_reports_what_the_folder_holds(tmp_path):
    out = tmp_path / "s"
    assert sweep(out, episodes=3).returncode == 0
    r = sweep(out, episodes=1)
    assert r.returncode == 0 and "3 episodes" in r.stdout
    assert "| 3 |" in (out / "report.md").read_text()


def _children(pid: int) -> list[int]:
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _start_big_sweep(out: Path) -> subprocess.Popen:
    exe = str(Path(sys.executable).with_name("bt-seek"))
    # SIGINT as a terminal delivers it: a test runner started in the background inherits SIGINT ignored
    # (POSIX shells ignore it for asynchronous commands), and Python then never raises KeyboardInterrupt
    p = subprocess.Popen([exe, "sweep", str(HEAT), "--episodes", "1000000", "--workers", "2", "--out", str(out), "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(_children(p.pid)) < 2:
        time.sleep(0.2)
    assert len(_children(p.pid)) >= 2, "the pool did not start"
    return p


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_a_huge_sweep_at_once_and_its_workers_with_it(tmp_path, sig):
    p = _start_big_sweep(tmp_path / "s")
    workers = _children(p.pid)
    time.sleep(1.0)
    t0 = time.monotonic()
    p.send_signal(sig)
    p.communicate(timeout=60)
    assert time.monotonic() - t0 < 15  # generous for a loaded machine; about a second unloaded
    assert p.returncode == 130
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)


def test_kill_9_of_a_sweep_takes_its_workers_with_it(tmp_path):
    p = _start_big_sweep(tmp_path / "s")
    workers = _children(p.pid)
    p.kill()
    p.wait(timeout=30)
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)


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


def test_workers_that_keep_dying_stop_the_sweep_with_one_line_error(tmp_path):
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


# -- SIGTERM during a report -------------------------------------------------------------------------------------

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
