"""Hostile and careless input, and faults at the edges: each handled as promised.

One line and exit status 2 for a mistake in the input (nothing written), a record that survives a
full disk and a second writer, sweeps that check every cell first and stop at once, and a CRTP
peer that no datagram can kill. The fuzz tests are in test_fuzz.py.
"""

from __future__ import annotations

import json
import math
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bt_seek import BtSeekError, SimClock
from bt_seek.tree.nodes import MAX_TREE_NODES
from bt_seek.run.record import RunRecord, check_writable, choose_record_dir, trajectory_rows
from bt_seek.tree.treefile import parse_override
from bt_seek_crazyflie import crtp
from bt_seek_crazyflie.peer import KEEP_SETPOINTS, MAX_HEIGHT, MAX_VELOCITY, peer_for_tree
from conftest import ROOT, TREES, alive

HEAT = TREES / "heat.yaml"
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


def bt_seek(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("bt-seek")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=cwd or ROOT, timeout=timeout)


def one_line_error(r: subprocess.CompletedProcess, *needles: str) -> str:
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bt-seek: error: "), r.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


# -- 1. amplification ----------------------------------------------------------------------------------

def subtree_bomb(levels: int, fan: int = 10) -> str:
    trees = ['<BehaviorTree ID="L0"><AlwaysSuccess/></BehaviorTree>']
    for k in range(1, levels + 1):
        kids = "".join(f'<SubTree ID="L{k - 1}"/>' for _ in range(fan))
        trees.append(f'<BehaviorTree ID="L{k}"><Sequence>{kids}</Sequence></BehaviorTree>')
    return f'<root BTCPP_format="4" main_tree_to_execute="L{levels}">{CONFIG}{"".join(trees)}</root>'


@pytest.mark.parametrize("levels", [5, 7, 12])
def test_subtree_instances_are_counted_as_they_are_built(tmp_path, levels):
    f = tmp_path / "bomb.xml"
    f.write_text(subtree_bomb(levels))
    assert f.stat().st_size < 4096
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = bt_seek("validate", str(f))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the child's CPU, counted once it is waited for
    assert r.returncode == 2
    assert f"more than {MAX_TREE_NODES} nodes once its SubTrees are instantiated" in r.stdout
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    assert 0 < cpu < 20  # about 1 s; the unbounded 5-level build took 41 s, the 7-level one did not end


def test_a_small_subtree_fan_out_still_builds(tmp_path):
    f = tmp_path / "fan.xml"
    f.write_text(subtree_bomb(3))  # 10**3 leaves: under the budget
    assert bt_seek("validate", str(f)).returncode == 0


def test_subtree_nesting_counts_across_subtrees(tmp_path):
    trees = ['<BehaviorTree ID="T0"><AlwaysSuccess/></BehaviorTree>']
    for k in range(1, 60):  # each level two deep (Inverter + SubTree): 120 through the SubTrees
        trees.append(f'<BehaviorTree ID="T{k}"><Inverter><SubTree ID="T{k - 1}"/></Inverter></BehaviorTree>')
    f = tmp_path / "deep.xml"
    f.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T59">{CONFIG}{"".join(trees)}</root>')
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and "nests more than 100 deep through its SubTrees" in r.stdout


def test_each_included_file_is_read_once(tmp_path):
    for i in range(5):
        inc = "".join(f'<include path="inc{i + 1}.xml"/>' for _ in range(30)) if i < 4 else ""
        body = f'<BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree>{CONFIG}' if i == 0 else ""
        (tmp_path / f"inc{i}.xml").write_text(f'<root BTCPP_format="4">{inc}{body}</root>')
    r = bt_seek("validate", str(tmp_path / "inc0.xml"), timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_include_cycles_are_still_found(tmp_path):
    (tmp_path / "a.xml").write_text(f'<root BTCPP_format="4"><include path="b.xml"/>{CONFIG}'
                                    '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    (tmp_path / "b.xml").write_text('<root BTCPP_format="4"><include path="a.xml"/></root>')
    r = bt_seek("validate", str(tmp_path / "a.xml"))
    assert r.returncode == 2 and "<include> cycle" in r.stdout


LAUGHS = "[&a [l, l, l, l, l, l, l, l, l], " + ", ".join(
    f"&{b} [{', '.join(['*' + a] * 9)}]" for a, b in zip("abcdefg", "bcdefgh")) + "]"


def test_yaml_aliases_in_a_set_value_are_bounded():
    with pytest.raises(BtSeekError, match="more than 50000 YAML nodes"):
        parse_override(f"scenario.x={LAUGHS}")


def test_yaml_aliases_in_an_xml_config_attribute_are_bounded(tmp_path):
    from xml.sax.saxutils import quoteattr

    f = tmp_path / "lol.xml"
    f.write_text(f'<root BTCPP_format="4"><BtSeekConfig><sensor type="heat"/><world type="sim"/>'
                 f'<scenario x={quoteattr(LAUGHS)}/></BtSeekConfig>'
                 '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and "<scenario x>: more than 50000 YAML nodes" in r.stdout


def test_a_deep_set_value_is_an_input_error():
    one_line_error(bt_seek("run", "trees/heat.yaml", "--no-record", "--set", "fwd_velocity=" + "[" * 5000 + "]" * 5000),
                   "--set fwd_velocity: nested too deep")


def test_yaml_aliases_in_the_tree_body_are_bounded_by_the_built_nodes(tmp_path):
    lines = ["sensor: heat", "world: sim", "tree:", "  Sequence:", "    children:",
             "    - Sequence: &a", "        children: [Run, Run, Run, Run, Run, Run, Run, Run, Run, Run]"]
    lines += ["    - Sequence: *a"] * 2000
    f = tmp_path / "alias.yaml"
    f.write_text("\n".join(lines) + "\n")
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and f"more than {MAX_TREE_NODES} nodes" in r.stdout


def test_a_merge_key_can_be_overridden_but_a_key_twice_is_refused():
    from bt_seek.yamlfile import load_yaml

    doc = load_yaml("base: &b {a: 1, b: 2}\nx:\n  <<: *b\n  a: 3\n", "m.yaml")
    assert dict(doc["x"]) == {"a": 3, "b": 2}
    doc = load_yaml("x:\n  <<: [{a: 1}, {a: 2, c: 4}]\n  b: 5\n", "m.yaml")
    assert dict(doc["x"]) == {"a": 1, "c": 4, "b": 5}  # YAML: the first mapping merged wins
    with pytest.raises(BtSeekError, match="duplicate key 'a'"):
        load_yaml("x:\n  <<: {a: 1}\n  a: 3\n  a: 4\n", "m.yaml")


# -- 2. scenario bounds --------------------------------------------------------------------------------

@pytest.mark.parametrize("setting, message", [
    ("scenario.arena=[500.0, 500.0]", "larger than 100 m on a side"),
    ("scenario.arena=[1000.0, 4.0]", "larger than 100 m on a side"),
    ("scenario.random_obstacles={cover: 0.1, size: 0}", "must be at least 0.01 m"),
    ("scenario.random_obstacles={cover: 0.5, size: 0.01}", "at most 1000 in all"),
    ("scenario.random_obstacles={count: 1000, size: 0.3, gap: 1.0}", "could not lay out the random obstacles"),
])
def test_scenario_values_are_bounded(setting, message):
    t0 = time.monotonic()
    one_line_error(bt_seek("run", "trees/heat.yaml", "--no-record", "--set", setting, timeout=120), message)
    assert time.monotonic() - t0 < 120


def test_a_large_arena_with_a_passage_check_uses_a_bounded_grid():
    from bt_seek_sim.scenario import MAX_ROUTE_CELLS, Scenario, has_route

    calls = []
    sc = Scenario(100.0, 100.0, (50.0, 50.0), (10.0, 10.0), 0.0, 0.5, None, [])
    budget = [10**9]
    assert has_route(sc, 0.45, budget=budget)
    calls.append(10**9 - budget[0])
    assert calls[0] <= MAX_ROUTE_CELLS // 400 + 1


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


def test_check_writable_accepts_what_can_be_written(tmp_path):
    check_writable(tmp_path / "new" / "deeper", "--out", folder=True)
    check_writable(tmp_path / "x.xml", "-o")
    (tmp_path / "x.xml").write_text("old")
    check_writable(tmp_path / "x.xml", "-o")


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


# -- 7. the CRTP peer as a network service --------------------------------------------------------------

CLIENT = ("127.0.0.1", 40000)
OTHER = ("127.0.0.1", 40001)


@pytest.fixture
def peer():
    clock = SimClock()
    p = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
    p.test_clock = clock
    yield p
    p.close()


def hover(vx: float = 0.0, vy: float = 0.0, yaw: float = 0.0, z: float = 0.3) -> bytes:
    return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, vy, yaw, z)


def fly(peer, packets, seconds: float = 1.0, addr=CLIENT) -> None:
    clock = peer.test_clock
    for _ in range(round(seconds / 0.01)):
        for data in packets:
            peer.handle(data, addr)
        clock.wait_until(clock.now() + 0.01)
        peer.step(clock.now())


@pytest.mark.parametrize("data", [
    bytes([crtp.header(crtp.LINKCTRL, crtp.LINK_ECHO)]) + b"x" * 31,
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"kalman",
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"\xff\xfe\x00x\x00\x01",
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"a" * 14 + b"\x00" + b"b" * 14 + b"\x00",
    bytes([crtp.header(crtp.LOGGING, 1), crtp.LOG_CREATE_V2]),
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE)]) + b"\x00",
    bytes([0x3C]) + b"\x00" * 40,
    hover(vx=math.nan),
    hover(z=math.inf),
])
def test_a_malformed_datagram_is_counted_not_fatal(peer, data):
    peer.handle(data, CLIENT)
    assert sum(peer.bad_packets.values()) == 1, peer.bad_packets
    peer.handle(data, CLIENT)
    assert sum(peer.bad_packets.values()) == 2
    assert sum(1 for e in peer.events if e.kind == "bad packet") == 1  # logged once per kind
    fly(peer, [hover(vx=0.2)], 1.0)
    assert peer.take_offs == 1 and not peer.crashed  # the drone still flies


def test_absurd_setpoints_are_clamped_and_the_step_stays_bounded(peer):
    fly(peer, [hover(z=0.3)], 1.0)
    t0 = time.process_time()
    fly(peer, [hover(vx=1e30, vy=-100.0, yaw=1e9, z=1e6)], 0.5)
    assert time.process_time() - t0 < 5
    sp = peer.setpoints[-1]
    assert (sp.vx, sp.vy, sp.z) == (MAX_VELOCITY, -MAX_VELOCITY, MAX_HEIGHT)


def test_one_client_at_a_time(peer):
    fly(peer, [hover(vx=0.1)], 1.0)
    fly(peer, [b"\x30\x00"], 0.5, addr=OTHER)  # another socket's stream while the client flies
    assert peer.client == CLIENT and peer.refused_packets == 50
    assert sum(1 for e in peer.events if e.kind == "refused") == 1
    fly(peer, [hover(vx=0.1)], 0.2)
    clock = peer.test_clock
    clock.wait_until(clock.now() + 3.0)  # the client goes quiet for longer than CLIENT_IDLE_S
    peer.handle(hover(), OTHER)
    assert peer.client == OTHER


def test_memory_is_bounded_whatever_is_sent(peer):
    fly(peer, [hover(vx=0.1)] * 3, 1.0)
    for _ in range(KEEP_SETPOINTS + 5000):
        peer.handle(hover(vx=0.1), CLIENT)
    for i in range(20000):
        peer.handle(bytes([0x30 | (i % 4), i % 256, 7]), CLIENT)
    assert len(peer.setpoints) == KEEP_SETPOINTS and peer.setpoints_total > KEEP_SETPOINTS
    assert len(peer.events) < 300 and len(peer.bad_packets) <= 257
    report = peer.report()
    assert report["setpoints"] == peer.setpoints_total and report["setpoints_kept"] == KEEP_SETPOINTS
