"""Replay logs that are hostile (cut, non-numeric, NaN, times that run backwards or never advance) are one-line
errors naming their file and line; a summary never holds NaN."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from bt_seek.run.record import RunRecord
from conftest import ROOT, TREES
from helpers import bt_seek, one_line_error

HEAT = str(TREES / "heat.yaml")
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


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
    assert needle in one_line_error(r), r.stderr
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
        assert needle in one_line_error(r), r.stderr


def test_a_summary_never_holds_nan(tmp_path):

    rec = RunRecord(tmp_path / "r")
    rec.write_json("summary.json", {"path_length_m": float("nan"), "x": [float("inf"), 1.0], "y": {"z": -float("inf")}})
    assert json.loads((tmp_path / "r" / "summary.json").read_text()) == {"path_length_m": None, "x": [None, 1.0],
                                                                         "y": {"z": None}}
