"""Start a swarm's trees on board and watch them, with cflib's own Swarm: the only script an on-board swarm needs.

Each drone runs the tree itself (the app of `bt-seek export TREE --format crazyflie-app`, or the simulated drones
of `bt-seek cfsim TREE --drones N --onboard`); this script sends no setpoint. For every drone at once (cflib's
`Swarm.parallel_safe`, one thread each) it sets `btseek.drone` (the drone's number, the sender of its peer-to-peer
packets), `btseek.seed` (the seed plus the drone's number) and `btseek.run` = 1, then watches `btseek.phase` and
`btseek.end` until the app's run is over, and sets `btseek.run` = 0 (which also lands a drone if you stop the
script early with Ctrl-C). The first drone to declare the source tells the others over the peer-to-peer radio,
and they land (their end is `team_declared`).

    bt-seek cfsim trees/heat-tuned.yaml --drones 3 --onboard --seed 9 --port 19850 --out peer &
    python examples/swarm_onboard.py udp://127.0.0.1:19850 udp://127.0.0.1:19851 udp://127.0.0.1:19852

It prints each drone's end and exits with 1 if any drone's run did not end, or ended by a fail-safe.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.swarm import CachedCfFactory, Swarm

ENDS = ("none", "declared", "tree_success", "tree_failure", "stopped", "sensor", "battery", "timeout", "landed",
        "team_declared")
GOOD = {"declared", "team_declared", "tree_success"}


def fly(scf, drone: int, seed: int, timeout: float, ends: dict) -> None:
    """One drone: start its app, wait (bounded) until its run is over and it is down, stop it."""
    cf = scf.cf
    latest: dict[str, float] = {}
    lock = threading.Lock()

    def on_data(timestamp: int, data: dict[str, float], conf: LogConfig) -> None:
        with lock:
            latest.update(data)

    log = LogConfig("btseek", period_in_ms=100)
    log.add_variable("btseek.phase", "uint8_t")
    log.add_variable("btseek.end", "uint8_t")
    log.data_received_cb.add_callback(on_data)
    cf.log.add_config(log)
    log.start()
    cf.param.set_value("btseek.drone", str(drone))
    cf.param.set_value("btseek.seed", str(seed + drone))
    cf.param.set_value("btseek.run", "1")
    t0, seen_running = time.monotonic(), False
    try:
        while time.monotonic() - t0 < timeout:
            time.sleep(0.1)
            with lock:
                phase, end = int(latest.get("btseek.phase", 0)), int(latest.get("btseek.end", 0))
            seen_running = seen_running or phase in (1, 2)
            if seen_running and phase == 3:  # done: the run is over and the drone is down
                ends[scf.cf.link_uri] = ENDS[end] if end < len(ENDS) else str(end)
                return
    finally:
        cf.param.set_value("btseek.run", "0")
        log.stop()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("uris", nargs="+", help="one cflib URI per drone, drone 0 first")
    ap.add_argument("--seed", type=int, default=0, help="btseek.seed of drone 0 (drone k: seed + k)")
    ap.add_argument("--timeout", type=float, default=420.0, help="give up (and stop the runs) after this many seconds")
    args = ap.parse_args(argv)
    cflib.crtp.init_drivers()
    ends: dict[str, str] = {}
    with Swarm(args.uris, factory=CachedCfFactory(rw_cache=None)) as swarm:
        swarm.parallel_safe(fly, {uri: [k, args.seed, args.timeout, ends] for k, uri in enumerate(args.uris)})
    for uri in args.uris:
        print(f"{uri}: the run is over: {ends.get(uri, 'did not end in time')}")
    return 0 if all(ends.get(uri) in GOOD for uri in args.uris) else 1


if __name__ == "__main__":
    sys.exit(main())
