"""A swarm of simulated Crazyflies: ``bt-seek cfsim TREE --drones N``.

N peers (:class:`~bt_seek_crazyflie.peer.CrazyfliePeer`), each on its own UDP port (its own URI, as each real
drone has its own radio address), in front of one simulated arena holding N drones (the sim world with
``scenario.drones: N``). Each peer serves its drone's view of the arena: its logs, its parameters, its
commander. The arena steps once for all of them, on one clock, so drones collide with each other and see
each other in their range beams. cflib's own :class:`cflib.crazyflie.swarm.Swarm` connects to them as to
three drones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bt_seek import BtSeekError, WallClock, World, load_tree_file, make_sensor, make_world, write_atomic

from .link import serve_peers


class _Seat:
    """Drone k of the arena as one peer's world: the view's commands, perception and ground truth; advancing it
    advances the arena, which steps every drone at once (and does nothing when it is there already)."""

    def __init__(self, arena: World, view: World) -> None:
        self._arena, self._view = arena, view

    def __getattr__(self, name: str) -> Any:
        return getattr(self._view, name)

    def advance(self, until: float) -> None:
        self._arena.advance(until)


class SwarmPeer:
    """N peers on one clock in front of one arena: serve them, stop them, report what happened to each.

    Args:
        peers: the drones' peers, drone 0 first; each one's world is its drone's seat in ``arena``.
        arena: the simulated world holding every drone.
    """

    def __init__(self, peers: list[Any], arena: World) -> None:
        self.peers = peers
        self.world = arena
        self.clock = peers[0].clock

    @property
    def uris(self) -> list[str]:
        """Each drone's cflib URI, drone 0 first."""
        return [f"udp://{p.host}:{p.port}" for p in self.peers]

    def serve(self, duration: float | None = None, once: bool = False, idle_exit: float = 2.0) -> None:
        """Serve every drone until :meth:`stop`, ``duration``, or (``once``) until each has flown and landed."""
        serve_peers(self.peers, duration=duration, once=once, idle_exit=idle_exit)

    def stop(self) -> None:
        """Ask :meth:`serve` to return (from a signal handler or another thread)."""
        for p in self.peers:
            p.stop()

    def close(self) -> None:
        """Close every socket (safe to call twice)."""
        for p in self.peers:
            p.close()

    def report(self) -> dict[str, Any]:
        """Each drone's report (:meth:`CrazyfliePeer.report`), drone 0 first, and the team's figures."""
        drones = [p.report() for p in self.peers]
        return {"drones": drones, "uris": self.uris, "seed": self.peers[0].seed,
                "take_offs": sum(d["take_offs"] for d in drones),
                "crashed": any(d["crashed"] for d in drones),
                "landed": all(d["landed"] for d in drones),
                "collisions": sum(d["collisions"] or 0 for d in drones),
                "setpoints": sum(d["setpoints"] for d in drones),
                "bad_packets": {k: v for d in drones for k, v in d["bad_packets"].items()},
                "refused_packets": sum(d["refused_packets"] for d in drones),
                "distance_to_source_m": min((d["distance_to_source_m"] for d in drones
                                             if d["distance_to_source_m"] is not None), default=None)}

    def write_record(self, folder: Path) -> None:
        """``peer.json`` (every drone's report) and ``setpoints-K.csv`` per drone K into ``folder``."""
        import json

        try:
            folder.mkdir(parents=True, exist_ok=True)
            for k, p in enumerate(self.peers):
                rows = ["t,kind,vx,vy,yaw_rate_deg_s,z"] + [
                    f"{sp.t:.6f},{sp.kind},{sp.vx:.4f},{sp.vy:.4f},{sp.yaw_rate:.3f},{sp.z:.4f}" for sp in p.setpoints]
                write_atomic(folder / f"setpoints-{k}.csv", "\n".join(rows) + "\n")
            write_atomic(folder / "peer.json", json.dumps(self.report(), indent=2) + "\n")
        except OSError as exc:
            raise BtSeekError(f"cfsim --out {folder}: cannot write the record ({exc.strerror or exc})") from None


def swarm_for_tree(tree: str | Path, drones: int, *, seed: int | None = None, overrides: list[str] | None = None,
                   scenario: str | None = None, onboard: bool = False, host: str = "127.0.0.1", port: int = 19850,
                   **kwargs: Any) -> SwarmPeer:
    """``drones`` peers flying in one arena that ``tree``'s scenario describes (with ``scenario.drones`` set to
    ``drones``), on ports ``port``, ``port + 1``, ... (or free ones, with port 0)."""
    from . import CrazyfliePeer

    if onboard:
        raise BtSeekError("cfsim --onboard flies one drone: a swarm's trees fly from the PC (bt-seek run ... "
                          "--world crazyflie --uri URI --uri URI ...)", choices=["--drones 1"])
    if port and port + drones - 1 > 65535:
        raise BtSeekError(f"cfsim --port {port} --drones {drones}: the drones' ports {port}-{port + drones - 1} "
                          "go past 65535")
    try:
        tf = load_tree_file(tree, overrides=[*(overrides or []), f"scenario.drones={drones}"], world="sim", seed=seed,
                            scenario=scenario)
        sensor = make_sensor(tf)
        arena = make_world(tf, sensor=sensor)
    except BtSeekError as exc:  # the team cfsim places is --drones, not a --set the user gave
        if exc.file == "--set" and exc.message.startswith(f"{drones} drones"):
            raise BtSeekError(exc.message, file=f"cfsim --drones {drones}") from None
        raise
    binding = sensor.binding("crazyflie")
    views = list(arena.drones())
    kwargs.setdefault("clock", WallClock())  # one clock for every peer: the arena's time
    peers: list[Any] = []
    try:
        for k, view in enumerate(views):
            p = CrazyfliePeer(view if k == 0 else _Seat(arena, view), binding, sensor_rate_hz=sensor.rate_hz,
                              seed=tf.run["seed"], host=host, port=port + k if port else 0, **kwargs)
            if k:
                p.rng = np.random.default_rng([tf.run["seed"], k])  # the faults' draws: drone k's own
            p.drone = k
            peers.append(p)
    except BaseException:
        for p in peers:
            p.close()
        raise
    return SwarmPeer(peers, arena)
