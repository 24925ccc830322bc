"""Helpers the test files share (one home each, instead of importing another test file's private names)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from bt_seek import SeekBehaviour, Status, load_tree_file
from bt_seek.tree.treefile import read_params_file

ROOT = Path(__file__).resolve().parents[1]
TREES = ROOT / "trees"
HEAT = TREES / "heat.yaml"
#: the paper's measurements, beside the checkout (../shared/seed-data); the tests that need them skip without
#: them, and fail under CI
SEED = ROOT.parent / "shared" / "seed-data"


# -- the command line ----------------------------------------------------------------------------------------------

def bt_seek(*args: str, cwd: Path | None = None, timeout: float = 300, env: dict[str, str] | None = None
            ) -> subprocess.CompletedProcess:
    """The installed ``bt-seek`` command (``python -m bt_seek.cli`` where there is none), its streams as text."""
    exe = Path(sys.executable).with_name("bt-seek")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "bt_seek.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=cwd or ROOT, timeout=timeout,
                          env=env)


def one_line_error(r: subprocess.CompletedProcess, *needles: str) -> str:
    """The one error line a refused command prints (exit status 2), holding each of ``needles``."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("bt-seek: error: "), (r.returncode, r.stderr)
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def installed_plugin(tmp_path: Path, group: str, name: str, source: str) -> dict[str, str]:
    """A plugin distribution on PYTHONPATH (a module and a dist-info with its entry point), for the CLI."""
    (tmp_path / "broken_plugin.py").write_text(textwrap.dedent(source))
    info = tmp_path / "broken_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{name} = broken_plugin:{name}\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}


# -- the seed data and the paper's flights -------------------------------------------------------------------------

def seed_data(rel):
    """A path under the seed data; the test skips without it (fails under CI)."""
    path = SEED / rel
    if not path.exists():
        if os.environ.get("CI"):
            pytest.fail(f"seed data missing under CI: {path}")
        pytest.skip(f"no seed data at {path}")
    return path


#: The authors' seven logged flights: (log folder, sensor, parameter file, decisions logged)
FLIGHTS = [("temp/controller/trial1", "heat", "heat-trial1", 94), ("temp/controller/trial3", "heat", "heat-trial3", 51),
           ("temp/controller/trial4", "heat", "heat-trial4", 13), ("temp/controller/trial5", "heat", "heat-trial5", 17),
           ("temp/controller/trial6", "heat", "heat-trial6", 45), ("light/trial1", "light", "light-trial1", 28),
           ("light/trial2", "light", "light-trial2", 119)]


def paper(kind: str, params: str) -> tuple[Path, list[str]]:
    """The paper tree of ``kind`` and the --set lines of one flight's parameter file."""
    return TREES / f"paper-{kind}.yaml", read_params_file(TREES / "paper-flights" / f"{params}.yaml")


# -- behaviours and ports ------------------------------------------------------------------------------------------

class Explodes(SeekBehaviour):
    """Raises on its 30th tick, to show what a crash leaves behind."""

    def initialise(self) -> None:
        self.n = getattr(self, "n", 0)

    def update(self) -> Status:
        self.n += 1
        if self.n >= 30:
            raise RuntimeError("boom")
        return Status.RUNNING


def free_ports() -> int:
    """A port P with P and P+1 free on 127.0.0.1 (the server binds both)."""
    for _ in range(100):
        with socket.socket() as a:
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
        if port >= 65534:
            continue
        try:
            with socket.socket() as b, socket.socket() as c:
                b.bind(("127.0.0.1", port))
                c.bind(("127.0.0.1", port + 1))
            return port
        except OSError:
            continue
    raise RuntimeError("no two free ports")


# -- the Crazyflie peer and cflib ----------------------------------------------------------------------------------

class Peer:
    """A peer serving in a thread of this process, stopped at the end."""

    def __init__(self, tree=HEAT, seed=5, faults=None, **kw):
        from bt_seek_crazyflie.peer import peer_for_tree

        self.peer = peer_for_tree(tree, seed=seed, port=0, faults=faults, **kw)
        self.uri = f"udp://127.0.0.1:{self.peer.port}"
        self.thread = threading.Thread(target=self.peer.serve, kwargs={"duration": 120}, daemon=True)
        self.thread.start()

    def close(self):
        self.peer.stop()
        self.thread.join(5)
        assert not self.thread.is_alive()


def connect(uri):
    """A cflib SyncCrazyflie for ``uri``, with no table cache."""
    from cflib.crazyflie import Crazyflie
    from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

    return SyncCrazyflie(uri, cf=Crazyflie(rw_cache=None))


def wait_for(condition, timeout: float = 5.0) -> bool:
    """Poll ``condition`` until it holds or ``timeout`` wall seconds pass: cflib's calls return before the
    peer (a thread sharing the GIL) has acted on them, later still on a loaded machine."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


def crazyflie_tree(uri, tree=HEAT, seed=5, extra=()):
    """``tree`` in the crazyflie world at ``uri``, giving up connecting after 2 s."""
    return load_tree_file(tree, world="crazyflie", seed=seed,
                          overrides=[f"world.uri={uri}", "world.connect_timeout=2", *extra])
