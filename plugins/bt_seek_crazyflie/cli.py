"""``bt-seek cfsim``: serve a simulated Crazyflie over CRTP/UDP for cflib to fly."""

from __future__ import annotations

import math
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import click



@click.command("cfsim")
@click.argument("tree", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--port", type=click.IntRange(0, 65535), default=19850, show_default=True,
              help="UDP port (cflib's udp driver scans 19850-19859); 0 picks a free one.")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to serve on.")
@click.option("--seed", type=int, default=None, help="Seed of the simulated world (default: the tree file's).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a setting (scenario.*, sensor.*).")
@click.option("--scenario", default=None, help="A scenario file or name, replacing the tree file's.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Write peer.json (what happened, with ground truth) and setpoints.csv here on exit.")
@click.option("--once", is_flag=True, help="Exit when a client that flew has landed and gone quiet for 2 s.")
@click.option("--duration", type=float, default=None, help="Exit after this many seconds.")
@click.option("--loss", type=click.FloatRange(0.0, 1.0), default=0.0,
              help="Fault: once flying, lose this fraction of packets each way.")
@click.option("--latency-ms", type=click.FloatRange(0.0, 10000.0), default=0.0, help="Fault: added one-way delay.")
@click.option("--silent-after", type=float, default=None, help="Fault: stop transmitting S s after take-off.")
@click.option("--die-after", type=float, default=None, help="Fault: close the socket S s after take-off.")
@click.option("--low-battery-after", type=float, default=None, help="Fault: battery at 2.9 V S s after take-off.")
@click.option("--sensor-stall-after", type=float, default=None,
              help="Fault: the sensor deck's log stops S s after take-off.")
@click.option("--no-deck", "missing", multiple=True, metavar="PARAM", help="Fault: this deck is absent (deck.bcFlow2).")
@click.option("--require-arming", is_flag=True,
              help="A drone a client must arm before it flies (CONFIG_MOTORS_REQUIRE_ARMING); a Crazyflie 2.1 arms itself.")
@click.option("--onboard", is_flag=True,
              help="Run the tree's C as the drone's app (export --format crazyflie-app, built for this machine): cflib "
                   "sets btseek.run = 1 and watches the btseek log group; docs/onboard.md.")
@click.option("--speed", type=click.FloatRange(0.1, 10.0), default=1.0, show_default=True,
              help="The simulated drone's clock runs this many times real time: for an on-board flight or a script "
                   "that measures no real time. A tree flown from the PC needs 1 (its setpoints come each real 0.1 s).")
@click.option("--drones", type=click.IntRange(1, 16), default=1, show_default=True,
              help="Serve a swarm: this many drones in one arena (scenario.drones), drone K on port PORT+K (or free "
                   "ports with --port 0); cflib's Swarm flies them, bt-seek run --uri URI --uri URI ... their trees.")
@click.option("--debug", is_flag=True, help="Show tracebacks for errors.")
def cfsim(tree: Path, port: int, host: str, seed: int | None, overrides: tuple[str, ...], scenario: str | None,
          out: Path | None, once: bool, duration: float | None, loss: float, latency_ms: float,
          silent_after: float | None, die_after: float | None, low_battery_after: float | None,
          sensor_stall_after: float | None, missing: tuple[str, ...], require_arming: bool, onboard: bool,
          speed: float, drones: int, debug: bool) -> None:
    """Serve a simulated Crazyflie in TREE's scenario, with TREE's sensor deck, for cflib on udp://HOST:PORT.

    \b
    bt-seek cfsim trees/heat.yaml --port 19850 &
    bt-seek run trees/heat.yaml --world crazyflie --uri udp://127.0.0.1:19850
    """
    from bt_seek import WallClock, check_writable

    from .peer import Faults, peer_for_tree

    if out is not None:
        check_writable(out, "--out", folder=True)  # before serving: the peer's record must not be lost at the end

    faults = Faults(loss=loss, latency_ms=latency_ms, silent_after=silent_after, die_after=die_after,
                    low_battery_after=low_battery_after, sensor_stall_after=sensor_stall_after,
                    missing_decks=tuple(missing))
    # a bad tree file, a port in use or an unknown deck raises BtSeekError: the bt-seek CLI's one error
    # boundary prints it on one line (with the traceback under --debug) and exits with status 2
    kwargs = dict(seed=seed, overrides=list(overrides), scenario=scenario, host=host, port=port, faults=faults,
                  require_arming=require_arming, onboard=onboard, clock=WallClock(rate=speed))
    if drones > 1:
        from .peer.swarm import swarm_for_tree

        peer: Any = swarm_for_tree(tree, drones, **kwargs)
        peers = peer.peers
    else:
        peer = peer_for_tree(tree, **kwargs)
        peers = [peer]
    for p in peers:
        p.warn = lambda line: click.echo(line, err=True)  # what the peer does not serve is said, not dropped

    def stop(signum: int, frame: Any) -> None:
        peer.stop()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
    _say_serving(peers, onboard, speed)
    sys.stdout.flush()
    try:
        peer.serve(duration=duration, once=once)
    finally:
        if out is not None:
            peer.write_record(out)
        for p in peers:
            _say_done(p.report(), f"drone {p.drone}: " if drones > 1 else "")


def _say_serving(peers: list[Any], onboard: bool, speed: float) -> None:
    """What cfsim serves, and where each drone stands (for the crazyflie world's world.start_* / world.starts)."""
    p0 = peers[0]
    truth = p0.world.ground_truth()
    where = f"; source at ({truth.source[0]:.2f}, {truth.source[1]:.2f}) m" if truth else ""
    app = " with the tree on board (set btseek.run = 1 to start it)" if onboard else ""
    app += f", at {speed:g}x real time" if speed != 1.0 else ""
    uris = ", ".join(f"udp://{p.host}:{p.port}" for p in peers)
    team = f"{len(peers)} drones, " if len(peers) > 1 else ""
    click.echo(f"cfsim: serving {uris} ({team}{p0.binding.variable} deck, seed {p0.seed}{where}){app}")
    poses = [p.world.ground_truth() for p in peers]
    if not all(poses):
        return
    if len(peers) == 1:  # the take-off pose in the arena's frame, for the crazyflie world's world.start_* (docs/crazyflie.md)
        click.echo(f"cfsim: the drone stands at ({truth.x:.4f}, {truth.y:.4f}) m heading {math.degrees(truth.yaw):.2f} deg "
                   f"in the arena's frame: --set world.start_x={truth.x:.4f} --set world.start_y={truth.y:.4f} "
                   f"--set world.start_yaw={math.degrees(truth.yaw):.2f}")
        return
    starts = ",".join(f"[{g.x:.4f},{g.y:.4f},{math.degrees(g.yaw):.2f}]" for g in poses)
    click.echo(f"cfsim: the drones stand at {', '.join(f'({g.x:.2f}, {g.y:.2f})' for g in poses)} m in the arena's "
               f"frame: --set 'world.starts=[{starts}]'")


def _say_done(r: dict[str, Any], who: str) -> None:
    d = r["distance_to_source_m"]
    click.echo(f"cfsim: {who}done: {r['take_offs']} take-off(s), {'CRASHED, ' if r['crashed'] else ''}"
               f"{'landed' if r['landed'] else 'in the air'}"
               + (f" {d:.2f} m from the source" if d is not None else "")
               + f", {r['collisions']} collisions, {r['setpoints']} setpoints"
               + (f", {sum(r['bad_packets'].values())} malformed and {r['refused_packets']} refused packets"
                  if r["bad_packets"] or r["refused_packets"] else ""))
