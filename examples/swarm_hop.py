"""Fly a swarm with cflib's own Swarm, nothing of bt-seek's: every drone takes off, flies a short hop ahead,
turns, and lands, all at once (one thread per drone, cflib's ``parallel_safe``).

Against three simulated drones in one arena (they see each other in their Multi-rangers and can collide):

    bt-seek cfsim trees/heat.yaml --drones 3 --port 19850 --out peer &
    python examples/swarm_hop.py udp://127.0.0.1:19850 udp://127.0.0.1:19851 udp://127.0.0.1:19852

On real drones, give their radio URIs (radio://0/80/2M/E7E7E7E701 ...). It prints each drone's
estimated position before and after, and exits with 1 if any drone could not be flown.
"""

from __future__ import annotations

import argparse
import sys

import cflib.crtp
from cflib.crazyflie.swarm import CachedCfFactory, Swarm
from cflib.positioning.motion_commander import MotionCommander


def hop(scf, distance: float) -> None:
    """One drone's flight: take off to 0.3 m, forward ``distance``, turn 90 degrees left, land."""
    with MotionCommander(scf, default_height=0.3) as mc:
        mc.forward(distance, velocity=0.2)
        mc.turn_left(90, rate=90)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("uris", nargs="+", help="one cflib URI per drone")
    ap.add_argument("--distance", type=float, default=0.2, help="the hop's length (m)")
    args = ap.parse_args(argv)
    cflib.crtp.init_drivers()
    with Swarm(args.uris, factory=CachedCfFactory(rw_cache=None)) as swarm:
        swarm.reset_estimators()
        before = dict(swarm.get_estimated_positions())  # cflib hands back the same dict each time
        try:
            swarm.parallel_safe(hop, {uri: [args.distance] for uri in args.uris})
        except Exception as exc:  # noqa: BLE001 - cflib wraps each drone's error; say the first and fail
            print(f"a drone could not be flown: {exc.__cause__ or exc}", file=sys.stderr)
            return 1
        after = swarm.get_estimated_positions()
    for uri in args.uris:
        b, a = before[uri], after[uri]
        print(f"{uri}: ({b.x:+.2f}, {b.y:+.2f}) -> ({a.x:+.2f}, {a.y:+.2f}) m, landed at z {a.z:.2f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
