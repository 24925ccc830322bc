"""Rerun recordings read back with rerun-sdk's reader, the summary picture, and headless behaviour."""

from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest

from bt_seek.run.rerun_stream import STATUS_COLOURS, packed
from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file
from py_trees.common import Status

from conftest import TREES, alive, descendants
from helpers import bt_seek


@pytest.fixture(scope="module")
def heat_record(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "heat1"
    r = bt_seek("run", "trees/heat.yaml", "--seed", "1", "--out", str(out), "--max-time", "60")
    assert r.returncode == 0, r.stderr
    return out


def chunks(rrd):
    import rerun.chunk as ch

    return list(ch.RrdReader(str(rrd)).store().stream())


def rows_of(rrd, entity, column):
    """(tick, value) of every row of ``entity`` that has ``column``, in tick order."""
    out = []
    for c in chunks(rrd):
        if str(c.entity_path) != entity or c.is_static:
            continue
        batch = c.to_record_batch()
        names = batch.schema.names
        col = next((n for n in names if n.endswith(column)), None)
        if col is None or "tick" not in names:
            continue
        ticks = batch.column(names.index("tick")).to_pylist()
        values = batch.column(names.index(col)).to_pylist()
        out += list(zip(ticks, values))
    return sorted(out, key=lambda tv: tv[0])


def static_value(rrd, entity, column):
    for c in chunks(rrd):
        if str(c.entity_path) == entity and c.is_static:
            batch = c.to_record_batch()
            col = next((n for n in batch.schema.names if n.endswith(column)), None)
            if col is not None:
                return batch.column(batch.schema.names.index(col)).to_pylist()[0]
    raise AssertionError(f"no static {column} on {entity}")


def test_the_record_keeps_a_recording_and_a_picture(heat_record):
    assert (heat_record / "recording.rrd").stat().st_size > 10_000
    assert (heat_record / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_picture_is_drawn_from_the_run_in_memory_as_from_the_record(heat_record, tmp_path):
    """The run draws summary.png from the rows it kept; the same picture comes from the record's files
    alone, and the in-memory one needs none of them."""
    from bt_seek.run.picture import Thinned, _thinned, summary_figure
    from bt_seek.run.record import trajectory_rows

    rows = _thinned(trajectory_rows(heat_record), 20_000)
    scene = json.loads((heat_record / "scene.json").read_text())
    summary = json.loads((heat_record / "summary.json").read_text())
    empty = tmp_path / "nothing-here"
    empty.mkdir()
    drawn = summary_figure(empty, rows=rows, scene=scene, summary=summary, out=tmp_path / "memory.png")
    again = summary_figure(heat_record, out=tmp_path / "files.png")
    assert drawn.read_bytes()[:8] == again.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(empty.iterdir()) == []  # nothing read from (or written to) the record folder
    # thinning keeps every k-th row, k doubling, whatever the length
    kept = Thinned(most=100)
    for i in range(1000):
        kept.add({"t": i})
    assert 50 <= len(kept.rows) <= 100 and [r["t"] for r in kept.rows[:3]] == [0, kept.step, 2 * kept.step]


def test_recording_entities_and_timelines(heat_record):
    cs = chunks(heat_record / "recording.rrd")
    entities = {str(c.entity_path) for c in cs}
    for e in ("/world/arena", "/world/obstacles/discs", "/world/source", "/world/start", "/world/field",
              "/world/drone", "/world/heading", "/world/beams", "/world/trajectory", "/signal/raw",
              "/signal/filtered", "/signal/prev", "/signal/distance", "/tree/graph", "/tree/snapshot", "/log"):
        assert e in entities, e
    timelines = {t for c in cs for t in c.timeline_names}
    assert timelines == {"tick", "sim_time"}  # no wall-clock timeline in simulation


def test_the_trajectory_is_one_entity_whose_stretches_make_the_whole_path(heat_record):
    cs = chunks(heat_record / "recording.rrd")
    assert not any(str(c.entity_path).startswith("/world/trajectory/") for c in cs)  # no pieces
    stretches = rows_of(heat_record / "recording.rrd", "/world/trajectory", "strips")
    summary = json.loads((heat_record / "summary.json").read_text())
    assert [t for t, _ in stretches] == [t for t in range(summary["ticks"]) if (t + 1) % 10 == 0 or
                                         t == summary["ticks"] - 1 or (t + 1) % 500 == 0]
    path = []
    for i, (_, (strip,)) in enumerate(stretches):
        if i:
            assert strip[0] == path[-1]  # each stretch starts where the last ended
            strip = strip[1:]
        path += strip
    traj = list(csv.DictReader((heat_record / "trajectory.csv").open()))
    want = [[float(np.float32(float(r["true_x"]))), float(np.float32(float(r["true_y"])))] for r in traj]
    assert len(path) == len(want) and all(np.allclose(a, b, atol=1e-6) for a, b in zip(path, want))


def test_one_row_per_tick(heat_record):
    summary = json.loads((heat_record / "summary.json").read_text())
    drone = rows_of(heat_record / "recording.rrd", "/world/drone", "positions")
    assert [t for t, _ in drone] == list(range(summary["ticks"]))
    beams = rows_of(heat_record / "recording.rrd", "/world/beams", "strips")
    assert len(beams) == summary["ticks"] and all(len(v) == 4 for _, v in beams)
    traj = list(csv.DictReader((heat_record / "trajectory.csv").open()))
    x0, y0 = float(traj[17]["x"]), float(traj[17]["y"])
    assert drone[17][1][0] == pytest.approx([x0, y0], abs=1e-5)
    # the height, every tick: on the ground, climbing to the take-off height, flying there
    height = rows_of(heat_record / "recording.rrd", "/flight/height", "scalars")
    assert [t for t, _ in height] == list(range(summary["ticks"]))
    z = [v[0] if isinstance(v, list) else v for _, v in height]
    assert z[0] == pytest.approx(float(traj[0]["z"]), abs=1e-9) and z[0] < 0.05
    assert max(z) == pytest.approx(0.3, abs=0.01) and z[100] == pytest.approx(float(traj[100]["z"]), abs=1e-9)


def test_status_colour_of_a_known_node_at_a_known_tick(heat_record):
    rrd = heat_record / "recording.rrd"
    ids = static_value(rrd, "/tree/graph", "node_ids")
    colours = dict(rows_of(rrd, "/tree/graph", "colors"))
    running, invalid = packed(STATUS_COLOURS[Status.RUNNING]), packed(STATUS_COLOURS[Status.INVALID])
    # tick 0: the drone is taking off, so TakeOff and the mission above it are RUNNING, the seek loop not yet ticked
    assert colours[0][ids.index("TakeOff")] == running
    assert colours[0][ids.index("mission")] == running
    assert colours[0][ids.index("seek loop")] == invalid
    # the first tick the trajectory shows a tumble: Tumble is RUNNING there
    traj = list(csv.DictReader((heat_record / "trajectory.csv").open()))
    k = next(int(r["tick"]) for r in traj if r["node"] == "Tumble")
    assert colours[k][ids.index("Tumble")] == running
    assert colours[k][ids.index("avoid")] != running


def test_beams_under_the_threshold_are_red(tmp_path):
    tf = load_tree_file(TREES / "heat.yaml", seed=1, overrides=["run.max_time=60"])
    runner = Runner(tf, record_dir=tmp_path / "rec")
    runner.record_rerun(tmp_path / "rec.rrd")
    runner.run()
    traj = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    beams = dict(rows_of(tmp_path / "rec.rrd", "/world/beams", "colors"))
    red = packed((230, 40, 40))
    for row in traj:
        k = int(row["tick"])
        for i, d in enumerate(("front", "back", "left", "right")):
            near = row[d] != "" and float(row[d]) < 0.35
            assert (beams[k][i] == red) == near


def test_headless_rerun_falls_back_to_saving(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    import subprocess
    import sys
    from pathlib import Path

    exe = Path(sys.executable).with_name("bt-seek")
    r = subprocess.run([str(exe), "run", str(TREES / "light.yaml"), "--rerun", "--no-record", "--max-time", "5",
                        "-q"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "no display here" in r.stderr and "saving the recording instead" in r.stderr
    assert (tmp_path / "light-seed0.rrd").exists()
    v = subprocess.run([str(exe), "view", str(tmp_path / "light-seed0.rrd")], capture_output=True, text=True,
                       env=env, timeout=60)
    assert v.returncode == 2 and "no display here" in v.stderr and "--web" in v.stderr


def test_no_rrd_and_explicit_rrd(tmp_path):
    r = bt_seek("run", "trees/heat.yaml", "--max-time", "5", "--out", str(tmp_path / "a"), "--no-rrd")
    assert r.returncode == 0 and not (tmp_path / "a" / "recording.rrd").exists()
    r = bt_seek("run", "trees/heat.yaml", "--max-time", "5", "--no-record", "--rrd", str(tmp_path / "x.rrd"))
    assert r.returncode == 0 and (tmp_path / "x.rrd").exists()
    r = bt_seek("run", "trees/heat.yaml", "--max-time", "5", "--no-record", "--rrd", str(tmp_path / "x.rrd"))
    assert r.returncode == 2 and "--force" in r.stderr


def test_runs_that_differ_only_in_a_setting_get_different_recording_ids():
    """Rerun merges recordings that share an id; the id names the tree and seed and digests the rest."""
    import subprocess
    import sys

    from bt_seek.run.rerun_stream import recording_id

    def rid(*overrides, seed=3):
        return recording_id(load_tree_file(TREES / "heat.yaml", seed=seed, overrides=list(overrides)))

    base = rid()
    assert base.startswith("heat-seed3-") and base == rid()  # the same run, the same id
    others = [rid("fwd_velocity=0.2"), rid("scenario.success_radius=0.4"), rid("sensor.tau=2.0"),
              rid("world.range_noise=0.0"), rid("run.max_time=100"), rid(seed=4)]
    assert len({base, *others}) == 1 + len(others)
    # and across processes (no per-process hash seed in it)
    code = ("from bt_seek import load_tree_file; from bt_seek.run.rerun_stream import recording_id; "
            f"print(recording_id(load_tree_file({str(TREES / 'heat.yaml')!r}, seed=3)))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == base


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of the TCP sockets process ``pid`` listens on, from /proc (Linux)."""
    import os
    import re

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.match(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in open(table).read().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:  # LISTEN
                addr, port = f[1].rsplit(":", 1)
                ip = ".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0)) if len(addr) == 8 else addr
                found.add((ip, int(port, 16)))
    return found


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads /proc")
def test_view_web_serves_on_loopback_only_and_sigterm_stops_the_server(heat_record):
    """`bt-seek view --web` binds 127.0.0.1 unless told otherwise, on the ports given, and stopping it
    stops Rerun's server too (it used to keep serving)."""
    import signal
    import subprocess
    import sys
    import time

    web, grpc = _free_port(), _free_port()
    view = subprocess.Popen([sys.executable, "-m", "bt_seek.cli", "view", str(heat_record), "--web",
                             "--web-port", str(web), "--port", str(grpc)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        servers, sockets = [], set()
        while time.monotonic() < deadline and {web, grpc} - {p for _, p in sockets}:
            servers = descendants(view.pid)  # the rerun wrapper script, and the viewer binary it runs
            sockets = set().union(*(_listening(pid) for pid in servers))
            time.sleep(0.2)
        assert sockets == {("127.0.0.1", web), ("127.0.0.1", grpc)}, sockets
        view.send_signal(signal.SIGTERM)
        view.wait(timeout=30)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(alive(pid) for pid in servers):
            time.sleep(0.1)
        assert not any(alive(pid) for pid in servers)
    finally:
        if view.poll() is None:
            view.kill()
    said = view.stderr.read()
    assert f"open http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy (Ctrl-C" in said, said


def _path_pixels(png: bytes) -> int:
    """How many pixels of the run's path colour (220, 30, 30: rerun_stream's _PATH) a screenshot has."""
    import io

    from matplotlib import image

    rgb = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(int)
    return int(((abs(rgb[..., 0] - 220) < 30) & (rgb[..., 1] < 70) & (rgb[..., 2] < 70)).sum())


def _browser():
    """Headless Chromium through chromedriver (Debian's chromium and chromium-driver), drawing WebGL in software."""
    import shutil

    if not os.environ.get("CI"):  # under CI (.ci/run installs both) a missing one is a failure, not a skip
        pytest.importorskip("selenium")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    driver = shutil.which("chromedriver")
    if driver is None and not os.environ.get("CI"):
        pytest.skip("no chromedriver (apt install chromium chromium-driver)")
    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1100,700",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(driver), options=options)


@pytest.mark.slow
def test_the_page_view_web_names_shows_the_run_in_a_real_browser(heat_record, tmp_path):
    """Opened in headless Chromium, the URL `view --web` prints draws the run (its path, in the map); the viewer's
    root, which it used to print, is Rerun's empty welcome page (issue 40, defect 11)."""
    import re
    import signal
    import subprocess
    import sys
    import time

    web, grpc = _free_port(), _free_port()
    browser = _browser()  # first: it skips where there is no browser (outside CI)
    from selenium.common.exceptions import TimeoutException

    view = subprocess.Popen([sys.executable, "-m", "bt_seek.cli", "view", str(heat_record), "--web",
                             "--web-port", str(web), "--port", str(grpc)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = view.stderr.readline()
        url = re.search(r"open (http://\S+)", line).group(1)
        shots = {}
        for name, page in (("welcome", f"http://127.0.0.1:{web}/"), ("run", url)):
            deadline, best, png, seen = time.monotonic() + 90, 0, None, 0
            browser.get(page)
            while time.monotonic() < deadline:  # the viewer loads (wasm), connects and draws; poll its pixels
                time.sleep(2.0)
                try:
                    png = browser.get_screenshot_as_png()
                except TimeoutException:  # the renderer is busy (software WebGL on a loaded machine): not yet
                    continue
                seen += 1
                best = max(best, _path_pixels(png))
                if best > 500 or (name == "welcome" and seen >= 3):
                    break
            assert png is not None, f"no screenshot of the {name} page in 90 s"
            shots[name] = (best, png)
            (tmp_path / f"{name}.png").write_bytes(png)
    finally:
        browser.quit()
        view.send_signal(signal.SIGTERM)
        try:
            view.wait(timeout=30)
        except subprocess.TimeoutExpired:
            view.kill()
    assert shots["run"][0] > 500, f"the run's page shows no path ({shots['run'][0]} pixels): {tmp_path}/run.png"
    assert shots["welcome"][0] < 50, shots["welcome"][0]  # the root alone shows no run: the check can fail


def test_the_tree_graph_is_laid_out_as_the_tree():
    from bt_seek.tree.builder import build_tree
    from bt_seek.contracts.registry import registry
    from bt_seek.run.rerun_stream import tree_layout

    root = build_tree(load_tree_file(TREES / "heat.yaml"), registry()).root
    nodes = list(root.iterate())
    pos = {id(n): tuple(p) for n, p in zip(nodes, tree_layout(root, nodes))}
    assert len(set(pos.values())) == len(nodes)  # no two nodes on one spot
    for n in nodes:
        if n.children:
            kids = [pos[id(c)] for c in n.children]
            assert all(k[1] > pos[id(n)][1] for k in kids)  # children one row below
            assert min(k[0] for k in kids) <= pos[id(n)][0] <= max(k[0] for k in kids)  # parent over them
            assert [k[0] for k in kids] == sorted(k[0] for k in kids)  # in their order


# -- summary.png: extreme values and the last action (#36 W3, #40 defect 1) ------------------------------------------

def _rows(n, action, signal):
    return [{"t": 0.1 * k, "x": 1.0, "y": 1.0, "z": 0.3, "action": action(k), "signal": signal(k),
             "signal_filtered": signal(k), "distance": 1.0} for k in range(n)]


@pytest.mark.parametrize("signal", [lambda k: -1e308, lambda k: 1e308 if k % 2 else -1e308, lambda k: float("inf"),
                                    lambda k: "nan"])
def test_the_picture_draws_extreme_readings_without_crashing(tmp_path, signal):
    from bt_seek.run.picture import draw_summary

    fig = draw_summary(_rows(50, lambda k: "run", signal), {"arena": [3, 3]}, {"sensor_units": "degC"})
    fig.savefig(tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000


def test_the_last_action_is_shaded_to_the_end_of_the_run():
    from matplotlib.figure import Figure

    from bt_seek.run.picture import _shade_actions

    rows = _rows(400, lambda k: "run" if k < 35 else "cast", lambda k: 20.0)  # ends casting, as a timeout does
    bx = Figure().subplots()
    shaded = _shade_actions(bx, rows, [r["t"] for r in rows])
    assert [a for a, _ in shaded] == ["run", "cast"]
    cast = bx.collections[1].get_paths()[0].vertices
    assert cast[:, 0].min() == pytest.approx(3.5) and cast[:, 0].max() == pytest.approx(39.9)


def test_a_swarms_recording_draws_every_drone_its_path_and_beams_and_the_packets_between_them(tmp_path):
    """Rerun shows a swarm: drone 0 where a one-drone run has it, each other drone under world/team/K (where it is,
    its beams and its path, in summary.png's colour), and world/radio the packets the radio delivered, each a line
    from its sender to its receiver."""
    import csv

    out = tmp_path / "swarm"
    r = bt_seek("run", "trees/swarm-heat.yaml", "--seed", "1", "--out", str(out), "--max-time", "30")
    assert r.returncode == 0, r.stderr
    rrd = out / "recording.rrd"
    team = {}
    for row in csv.DictReader((out / "team.csv").open()):
        team.setdefault(int(row["drone"]), []).append((int(row["tick"]), float(row["x"]), float(row["y"])))
    assert sorted(team) == [0, 1, 2]
    for k in (1, 2):
        drawn = rows_of(rrd, f"/world/team/{k}/drone", "positions")
        assert len(drawn) == len(team[k])  # every tick of drone k
        tick, (x, y) = drawn[-1][0], drawn[-1][1][0]
        last = next(p for p in team[k] if p[0] == tick)
        assert (x, y) == pytest.approx((last[1], last[2]), abs=1e-3)  # where team.csv has it
        assert len(rows_of(rrd, f"/world/team/{k}/beams", "strips")) == len(team[k])
        path = [p for _, strips in rows_of(rrd, f"/world/team/{k}/trajectory", "strips") for s in strips for p in s]
        assert len(path) >= len(team[k]) and path[0] == pytest.approx([team[k][0][1], team[k][0][2]], abs=1e-3)
    assert len(rows_of(rrd, "/world/drone", "positions")) == len(team[0])  # drone 0, as alone
    radio = rows_of(rrd, "/world/radio", "strips")
    delivered = sum(1 for row in csv.DictReader((out / "radio.csv").open()) if row["outcome"] == "delivered")
    assert radio and 0 < sum(len(strips) for _, strips in radio) <= delivered
    ends = {tuple(round(v, 3) for v in p) for _, strips in radio for s in strips for p in s}
    assert len(ends) >= 3  # lines between different drones' places
