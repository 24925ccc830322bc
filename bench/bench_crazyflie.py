"""The Crazyflie path over loopback: tick-to-setpoint latency and the tick rate the loop sustains.

    python bench/bench_crazyflie.py                 # 10, 50 and 100 Hz, 10 s each
    python bench/bench_crazyflie.py --rates 10 200 --seconds 20

A ``bt-seek cfsim`` peer runs in its own process (as a drone would be its own machine), and the
real cflib connects to it over udp://127.0.0.1.

1. Latency: a loop shaped like the runner's tick (read pose, ranges and signal, then command a
   new velocity) sends a distinct setpoint every tick. The peer logs when each one arrives; both
   processes read the same system-wide monotonic clock, so the latency from the start of the tick
   to the setpoint's arrival at the peer is exact. Median and 99th percentile, per tick rate.
2. Sustained rate: the heat tree itself, run by the Runner at each tick rate for the given time.
   Achieved ticks per second, how late the slowest ticks end (99th percentile, against the
   schedule), and CPU time per tick (this process: tree, cflib's threads, the log callbacks).
"""

from __future__ import annotations

import argparse
import csv
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bt_seek import load_tree_file
from bt_seek.run.runner import Runner

ROOT = Path(__file__).resolve().parent.parent
HEAT = ROOT / "trees" / "heat.yaml"


def start_peer(out: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "bt_seek.cli", "cfsim", str(HEAT), "--port", "0", "--seed", "5",
                             "--out", str(out)], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    line = proc.stdout.readline()
    if not line.startswith("cfsim: serving"):
        raise SystemExit(f"the peer did not start: {line}")
    return proc, line.split()[2]


def stop_peer(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=20)


def latency(rate: float, seconds: float) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        peer, uri = start_peer(Path(tmp) / "peer")
        try:
            tf = load_tree_file(HEAT, world="crazyflie", overrides=[f"world.uri={uri}"])
            world = Runner(tf).world
            clock = world.clock
            world.take_off(0.3, 1.0)
            world.advance(clock.now() + 1.5)
            starts: dict[int, float] = {}
            period = 1.0 / rate
            t = clock.now()
            for i in range(1, int(seconds * rate) + 1):
                tick_start = clock.now()
                world.pose(), world.ranges(), world.signal()
                vx = 1e-4 * (1 + i % 1000)  # each tick's differs from the last one's, never 0
                starts[i] = clock.epoch + tick_start
                world.set_velocity(vx, 0.0, 0.0)
                t += period
                world.advance(t)
            world.close()
        finally:
            stop_peer(peer)
        report = json.loads((Path(tmp) / "peer" / "peer.json").read_text())
        epoch = report["clock_epoch"]
        rows = list(csv.DictReader((Path(tmp) / "peer" / "setpoints.csv").open()))
    # UDP on loopback keeps order: the i-th change of vx the peer sees is the i-th tick's setpoint
    # (the setpoints in between are the world's refreshes of the same command)
    arrivals: list[float] = []
    last_vx, i = 0.0, 0
    for r in rows:
        if r["kind"] != "hover":
            continue
        vx = float(r["vx"])
        if vx != last_vx and vx != 0.0:
            i += 1
            if i in starts:
                arrivals.append(epoch + float(r["t"]) - starts[i])
        last_vx = vx
    lat = np.array(arrivals) * 1000.0
    return {"rate": rate, "n": len(lat), "sent": len(starts), "median_ms": float(np.median(lat)),
            "p99_ms": float(np.percentile(lat, 99)), "max_ms": float(lat.max())}


def sustained(rate: float, seconds: float) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        peer, uri = start_peer(Path(tmp) / "peer")
        try:
            tf = load_tree_file(HEAT, world="crazyflie", seed=5,
                                overrides=[f"world.uri={uri}", f"run.tick_hz={rate}", f"run.max_time={seconds}"])
            runner = Runner(tf)
            world, stamps = runner.world, []
            observe = world.observe

            def stamped(t: float, action: str) -> None:  # the end of every tick, on the world's clock
                stamps.append((t, world.clock.now()))
                observe(t, action)

            world.observe = stamped
            cpu0 = time.process_time()
            s = runner.run(catch_sigint=False).summary
            cpu = time.process_time() - cpu0
        finally:
            stop_peer(peer)
    t = np.array(stamps)
    offset = t[:, 1] - t[:, 0]
    late = offset - np.median(offset)  # how far each tick ends behind its usual place in the schedule
    return {"rate": rate, "ticks": s["ticks"], "achieved_hz": (len(t) - 1) / (t[-1, 1] - t[0, 1]),
            "late_p99_ms": float(np.percentile(late, 99)) * 1000, "cpu_us_per_tick": cpu / s["ticks"] * 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rates", type=float, nargs="+", default=[10, 50, 100])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--write", action="store_true", help="save the results as docs/figures/bench_crazyflie.json")
    a = ap.parse_args()
    lat, sus = [], []
    print("tick-to-setpoint latency over udp://127.0.0.1 (cflib -> cfsim peer)")
    print(f"{'tick Hz':>8} {'setpoints':>10} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
    for rate in a.rates:
        r = latency(rate, a.seconds)
        lat.append(r)
        print(f"{r['rate']:8.0f} {r['n']:>5}/{r['sent']:<4} {r['median_ms']:10.3f} {r['p99_ms']:8.3f} {r['max_ms']:8.3f}")
    print("\nthe heat tree through the Runner against the peer (wall clock)")
    print(f"{'tick Hz':>8} {'ticks':>7} {'achieved Hz':>12} {'late p99 ms':>12} {'CPU us/tick':>12}")
    for rate in a.rates:
        r = sustained(rate, a.seconds)
        sus.append(r)
        print(f"{r['rate']:8.0f} {r['ticks']:7d} {r['achieved_hz']:12.1f} {r['late_p99_ms']:12.2f} "
              f"{r['cpu_us_per_tick']:12.0f}")
    if a.write:
        sys.path.insert(0, str(ROOT / "bench"))
        from figures import save

        save("bench_crazyflie", {"seconds": a.seconds, "latency": lat, "sustained": sus})


if __name__ == "__main__":
    main()
