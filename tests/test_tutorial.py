"""docs/tutorial.md, run as a newcomer would: every ``$ command`` of its console blocks, in order, in
one fresh folder, each command's standard output held to the lines the page shows.

In an expected line, ``...`` matches any text. A command ending in `` &`` is started in the
background, and ``kill -INT %1`` interrupts it. The page's UDP port is swapped for a free one.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, free_udp_port

DOC = ROOT / "docs" / "tutorial.md"


def steps(text: str) -> list[tuple[str, list[str]]]:
    """(command, expected stdout lines) for every ``$`` line of the page's console blocks."""
    out: list[tuple[str, list[str]]] = []
    for block in re.findall(r"```console\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            if line.startswith("$ "):
                out.append((line[2:], []))
            elif out:
                out[-1][1].append(line)
    return out


def matches(expected: list[str], got: list[str]) -> bool:
    if len(expected) != len(got):
        return False
    for want, line in zip(expected, got):
        pattern = "^" + ".*".join(re.escape(part) for part in want.split("...")) + "$"
        if not re.match(pattern, line):
            return False
    return True


def test_the_tutorial_page_has_the_steps_it_promises():
    cmds = [c for c, _ in steps(DOC.read_text())]
    for needle in ("bt-seek init", "bt-seek validate", "bt-seek show", "bt-seek run", "bt-seek sweep", "bt-seek cfsim",
                   "--world crazyflie"):
        assert any(needle in c for c in cmds), needle
    assert "(img/tutorial-summary.png)" in DOC.read_text() and (ROOT / "docs" / "img" / "tutorial-summary.png").is_file()
    assert "docs/tutorial.md" in (ROOT / "README.md").read_text()


@pytest.mark.slow
def test_every_command_of_the_tutorial_gives_the_output_it_shows(tmp_path):
    pytest.importorskip("cflib")
    port = str(free_udp_port())
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    cwd = tmp_path
    background: list[subprocess.Popen] = []
    try:
        for command, expected in steps(DOC.read_text()):
            command = command.replace("19850", port)
            if command.startswith("cd "):
                cwd = cwd / command[3:].strip()
                continue
            if command == "kill -INT %1":
                background[0].send_signal(signal.SIGINT)
                background[0].wait(timeout=60)
                continue
            if command.endswith(" &"):
                log = tmp_path / f"background-{len(background)}.log"
                with log.open("w") as sink:
                    background.append(subprocess.Popen(shlex.split(command[:-2]), cwd=cwd, env=env,
                                                       stdout=sink, stderr=subprocess.STDOUT))
                # as the page says: wait for the peer to say it is serving before the next command
                deadline = time.monotonic() + 120
                while "cfsim: serving" not in log.read_text() and time.monotonic() < deadline:
                    assert background[-1].poll() is None, log.read_text()
                    time.sleep(0.1)
                assert "cfsim: serving" in log.read_text(), log.read_text()
                continue
            r = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
            assert r.returncode == 0, f"{command}\n{r.stderr}"
            got = r.stdout.splitlines()
            assert matches(expected, got), f"$ {command}\nthe page shows:\n" + "\n".join(expected) + \
                "\nbut it printed:\n" + "\n".join(got)
    finally:
        for p in background:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=30)
    assert (cwd / "runs" / "my-heat-seed0" / "trajectory.csv").is_file()  # the flight's record


def test_the_output_check_fails_on_a_different_line():
    assert matches(["found ... -> runs/x"], ["found the source -> runs/x"])
    assert not matches(["found ... -> runs/x"], ["found the source -> runs/y"])
    assert not matches(["trees/my-heat.yaml: ok"], ["trees/my-heat.yaml: ok", "extra"])
    assert not matches(["a (b)"], ["a xby"])  # the page's text is literal but for ...
