"""A sweep of a tree with a plugin behaviour and a plugin sensor (neither with a batch form): the reference engine
against the batch engine, which runs the plugin's leaf in the C derived from its Python and the sensor's model per
episode (bt_seek.PerEpisodeField).

    python bench/per_episode.py                    # 100 episodes, 2 workers, 3 repeats of each, whole process
    python bench/per_episode.py --episodes 200 --repeats 5

The plugins are a distribution put on PYTHONPATH, as a user's installed package would be: a "Cast" behaviour
(strafe sideways for a second, a tumble decision) in place of heat.yaml's Tumble, and a "gas" sensor (the
field ``bt-seek new sensor`` writes: background + peak / (1 + (d / length)^2), white noise, 10 Hz) in place
of heat. Each repeat times the
whole `bt-seek sweep` command (start-up, the process pool, the report), the engines interleaved, and
prints episodes per second: the median and the best of the repeats, each labelled.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CAST = '''
import math

from bt_seek import FieldModel, Param, SeekBehaviour, Sensor, Status, binding_for


class GasModel(FieldModel):
    """background + peak / (1 + (d / length)^2) with white noise: a plugin model without a batch form."""

    def reset(self, rng, probe):
        self.rng = rng

    def expected(self, x, y, z, source):
        return 40.0 + 40.0 / (1.0 + (math.hypot(x - source[0], y - source[1]) / 0.8) ** 2)

    def sample(self, probe):
        value = self.expected(probe.x, probe.y, probe.z, probe.source)
        return value + self.noise_scale * 0.3 * self.rng.standard_normal()


class gas(Sensor):
    """A gas sensor plugin (a.u.)."""

    units = "a.u."
    rate_hz = 10.0
    description = "a gas field, plugin model"

    @binding_for("sim")
    def sim_binding(self):
        return GasModel()


class Cast(SeekBehaviour):
    """Strafe left for cast_time seconds: a plugin behaviour without a batch form."""

    params = (Param("cast_time", float, 1.0, unit="s", min=0.0, max=60.0, description="how long to strafe"),)
    action = "cast"
    decision = "tumble"
    description = "strafe left for cast_time"

    def initialise(self):
        self._end = self.now() + self.p.cast_time

    def update(self):
        self.command.set_velocity(0.0, 0.2, 0.0)
        return Status.SUCCESS if self.now() >= self._end else Status.RUNNING
'''


def plugin(folder: Path) -> dict[str, str]:
    """The Cast plugin as an installed distribution under ``folder``; the environment that sees it."""
    (folder / "bench_cast.py").write_text(textwrap.dedent(CAST))
    info = folder / "bench_cast-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: bench-cast\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bt_seek.behaviours]\nCast = bench_cast:Cast\n"
                                          "[bt_seek.sensors]\ngas = bench_cast:gas\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bt-seek-per-episode-"))
    env = plugin(work)
    tree = work / "heat-cast.yaml"
    text = (ROOT / "trees" / "heat.yaml").read_text().replace("- Tumble ", "- Cast ")
    tree.write_text(re.sub(r"^sensor:.*$", "sensor: gas", text, count=1, flags=re.M))
    times: dict[str, list[float]] = {"reference": [], "batch": []}
    for k in range(args.repeats):
        for engine in times:
            out = work / f"{engine}-{k}"
            cmd = [sys.executable, "-m", "bt_seek", "sweep", str(tree), "--episodes", str(args.episodes), "--workers",
                   str(args.workers), "--engine", engine, "--first-seed", "10000", "--set", "stop_rise=25", "--out", str(out)]
            t0 = time.perf_counter()
            r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=work)
            times[engine].append(time.perf_counter() - t0)
            if r.returncode != 0:
                sys.exit(f"{engine}: exit {r.returncode}: {r.stderr.strip()}")
            line = next((x for x in r.stderr.splitlines() if x.startswith("bt-seek: sweep:")), "")
            if k == 0:
                found = sum('"found": true' in x for x in (out / "episodes.jsonl").read_text().splitlines())
                print(f"{line} [{found} of {args.episodes} found]")
    print(f"{args.episodes} episodes of heat.yaml with a plugin 'Cast' in place of Tumble and a plugin sensor 'gas' in "
          f"place of heat, {args.workers} workers, whole process, {args.repeats} repeats:")
    for engine, ts in times.items():
        print(f"  --engine {engine:<9}  median {statistics.median(ts):6.1f} s = {args.episodes / statistics.median(ts):5.1f} "
              f"episodes/s   best {min(ts):6.1f} s = {args.episodes / min(ts):5.1f} episodes/s")
    ratio = statistics.median(times["reference"]) / statistics.median(times["batch"])
    print(f"  batch / reference speed (medians): {ratio:.1f}x")


if __name__ == "__main__":
    main()
