"""Start the tree on board and watch it: the only cflib script an on-board flight needs.

The drone runs the tree itself (the app of `bt-seek export TREE --format crazyflie-app`, or the simulated
drone of `bt-seek cfsim TREE --onboard`); this script sends no setpoint. It sets `btseek.run` = 1, prints
the `btseek` log group and the state estimate once a second until the app's run is over, then sets
`btseek.run` = 0 (which also lands the drone if you stop the script early with Ctrl-C).

    bt-seek cfsim trees/heat-tuned.yaml --onboard --seed 5 --port 19850 &
    python examples/onboard_flight.py udp://127.0.0.1:19850
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

PHASES = ("idle", "running", "landing", "done")
ENDS = ("none", "declared", "tree_success", "tree_failure", "stopped", "sensor", "battery", "timeout", "landed",
        "team_declared")
VARIABLES = (("btseek.phase", "uint8_t"), ("btseek.end", "uint8_t"), ("btseek.decision", "int16_t"),
             ("btseek.ticks", "uint32_t"), ("btseek.filtered", "float"), ("stateEstimate.x", "float"),
             ("stateEstimate.y", "float"), ("stateEstimate.z", "float"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("uri", nargs="?", default="udp://127.0.0.1:19850")
    ap.add_argument("--seed", type=int, default=0, help="btseek.seed: the seed of the tree's random draws")
    ap.add_argument("--timeout", type=float, default=420.0, help="give up (and stop the run) after this many seconds")
    args = ap.parse_args(argv)
    cflib.crtp.init_drivers()
    latest: dict[str, float] = {}
    lock = threading.Lock()

    def on_data(timestamp: int, data: dict[str, float], conf: LogConfig) -> None:
        with lock:
            latest.update(data)

    with SyncCrazyflie(args.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        log = LogConfig("btseek", period_in_ms=100)
        for name, ctype in VARIABLES:
            log.add_variable(name, ctype)
        log.data_received_cb.add_callback(on_data)
        cf.log.add_config(log)
        log.start()
        cf.param.set_value("btseek.seed", str(args.seed))
        cf.param.set_value("btseek.run", "1")
        print(f"{args.uri}: btseek.run = 1", flush=True)
        t0, last_print, seen_running = time.monotonic(), 0.0, False
        try:
            while time.monotonic() - t0 < args.timeout:
                time.sleep(0.1)
                with lock:
                    now = dict(latest)
                phase = PHASES[int(now.get("btseek.phase", 0))]
                seen_running = seen_running or phase in ("running", "landing")
                if time.monotonic() - last_print >= 1.0:
                    last_print = time.monotonic()
                    print(f"{time.monotonic() - t0:6.1f} s  {phase:8} ticks {int(now.get('btseek.ticks', 0)):5d}  "
                          f"decision {int(now.get('btseek.decision', -1)):2d}  filtered {now.get('btseek.filtered', 0):7.2f}  "
                          f"at ({now.get('stateEstimate.x', 0):5.2f}, {now.get('stateEstimate.y', 0):5.2f}, "
                          f"{now.get('stateEstimate.z', 0):4.2f}) m", flush=True)
                if seen_running and phase == "done":
                    print(f"the run is over: {ENDS[int(now.get('btseek.end', 0))]}", flush=True)
                    return 0
            print("timed out: stopping the run", flush=True)
            return 1
        finally:
            cf.param.set_value("btseek.run", "0")
            time.sleep(0.3)  # let the write go out before the link closes
            log.stop()


if __name__ == "__main__":
    sys.exit(main())
