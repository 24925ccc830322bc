"""docs/python-api.md's code blocks, run in order in one namespace, as a reader would in a notebook."""

from __future__ import annotations

import contextlib
import io
import re

from conftest import ROOT

DOC = ROOT / "docs" / "python-api.md"


def test_every_code_block_of_the_python_api_page_runs(monkeypatch, tmp_path):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the page's record folder goes here
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 5
    monkeypatch.chdir(ROOT)  # the page's paths are the repository's (trees/heat.yaml)
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for block in blocks:
            exec(compile(block, str(DOC), "exec"), namespace)  # noqa: S102 - our own documentation
    printed = out.getvalue().splitlines()
    # what the page says happens, happens
    assert namespace["result"].trajectory is not None and len(namespace["rows"]) == namespace["result"].summary["ticks"]
    assert printed[0].split()[0] in ("found", "timeout", "battery", "false_declaration")
    files = eval(printed[2])  # noqa: S307 - the record folder's listing, printed by the page
    assert {"recording.rrd", "summary.json", "summary.png", "trajectory.csv", "tree.yaml", "scene.json"} <= set(files)
    assert printed[3].startswith("closest approach ") and printed[4].startswith("[")


def test_the_in_memory_trajectory_is_the_records_trajectory(tmp_path):
    """keep_trajectory's rows and trajectory.csv are the same ticks, the same values (as the CSV writes them)."""
    import csv

    from bt_seek import Runner, load_tree_file
    from bt_seek.run.record import TRAJECTORY_COLUMNS

    result = Runner(load_tree_file(ROOT / "trees" / "heat.yaml", seed=2, overrides=["run.max_time=30"]),
                    record_dir=tmp_path / "rec", keep_trajectory=True).run()
    written = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    assert len(written) == len(result.trajectory) == result.summary["ticks"]
    for mine, theirs in zip(result.trajectory, written):
        assert list(mine) == list(TRAJECTORY_COLUMNS)
        for key in ("tick", "signal_seq", "collisions"):
            assert str(mine[key]) == theirs[key]
        for key in ("signal", "signal_filtered", "front", "up"):  # written bit for bit
            assert (repr(float(mine[key])) if mine[key] is not None else "") == theirs[key]
        assert abs(mine["x"] - float(theirs["x"])) < 1e-6 and mine["action"] == theirs["action"]
