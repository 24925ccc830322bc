"""A swarm of simulated Crazyflies: ``bt-seek cfsim TREE --drones N``.

N peers (:class:`~bt_seek_crazyflie.peer.CrazyfliePeer`), each on its own UDP port (its own URI, as each real
drone has its own radio address), in front of one simulated arena holding N drones (the sim world with
``scenario.drones: N``). Each peer serves its drone's view of the arena: its logs, its parameters, its
commander. The arena steps once for all of them, on one clock, so drones collide with each other and see
each other in their range beams. cflib's own :class:`cflib.crazyflie.swarm.Swarm` connects to them as to
three drones.

With ``--onboard`` each drone runs the tree's app, and the apps talk as the firmware's do, over peer-to-peer
packets (``radiolinkSendP2PPacketBroadcast`` and ``p2pRegisterCB``): :class:`P2PHub` carries each packet an app
broadcasts to the others through :class:`bt_seek.radio.Radio`, the scenario's ``radio`` (range, loss, latency,
budget), and records every packet's fate at every receiver (``p2p.csv`` in ``--out``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from collections import deque

from bt_seek import (BtSeekError, Radio, RadioSettings, WallClock, World, load_tree_file, make_sensor, make_world,
                     stream, write_atomic)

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


#: The packets' fates a swarm's record keeps (the latest; the rest are counted).
KEEP_P2P = 100_000


class P2PHub:
    """The peer-to-peer radio between a swarm's on-board apps: what one broadcasts reaches the others through the
    radio model (the scenario's ``radio``), each packet's fate recorded.

    Args:
        peers: the swarm's peers, drone k at index k.
        settings: the radio's range, loss, latency and budget.
        seed: the run's seed: the radio's draws are ``stream(seed, "radio")``, as in the simulation's swarm.
    """

    def __init__(self, peers: list[Any], settings: RadioSettings, seed: int) -> None:
        self.peers = peers
        self.radio = Radio(settings, len(peers), stream(seed, "radio"), log_limit=KEEP_P2P)
        self.inbox: list[deque[bytes]] = [deque(maxlen=64) for _ in peers]  # the app's P2P queue, bounded
        self.log: deque[tuple[float, int, int, str, int, str]] = deque(maxlen=KEEP_P2P)
        self.logged = 0

    def send(self, peer: Any, t: float, payload: bytes) -> None:
        """Drone ``peer``'s app broadcasts ``payload`` at ``t``."""
        positions = []
        for p in self.peers:
            pose = p.world.pose()
            positions.append((pose.x, pose.y))
        self.radio.send(t, peer.drone, payload, np.array(positions))
        what = _describe(payload)
        for sent_t, sender, receiver, outcome, size in self.radio.take_log():
            self.log.append((sent_t, sender, receiver, outcome, size, what))
            self.logged += 1

    def arrived(self, peer: Any, t: float) -> list[bytes]:
        """The packets that have reached drone ``peer`` by ``t`` (each once)."""
        for packet in self.radio.receive(t):
            self.inbox[packet.receiver].append(packet.payload)
        box = self.inbox[peer.drone]
        out = list(box)
        box.clear()
        return out

    def report(self) -> dict[str, Any]:
        """The packets' fates, counted."""
        counts: dict[str, int] = {}
        for row in self.log:
            counts[row[3]] = counts.get(row[3], 0) + 1
        return {"outcomes": counts, "recorded": len(self.log), "total": self.logged}

    def csv(self) -> str:
        """``p2p.csv``: each packet's fate at each receiver (sent_t, sender, receiver, outcome, bytes, what)."""
        rows = ["sent_t,sender,receiver,outcome,bytes,what"]
        rows += [f"{t:.4f},{s},{r},{o},{n},{w}" for t, s, r, o, n, w in self.log]
        return "\n".join(rows) + "\n"


def _describe(payload: bytes) -> str:
    """A packet in a word: a declaration (the app's), or its size."""
    import struct

    if len(payload) == 8 and payload[0] == 1 and payload[2] == 1 and payload[3] == 255:
        return f"declared at {struct.unpack_from('<f', payload, 4)[0]:.2f} s"
    if len(payload) >= 3 and payload[0] == 1 and len(payload) == 3 + 5 * payload[2]:
        return f"{payload[2]} shared values"
    return f"{len(payload)} bytes"


class SwarmPeer:
    """N peers on one clock in front of one arena: serve them, stop them, report what happened to each.

    Args:
        peers: the drones' peers, drone 0 first; each one's world is its drone's seat in ``arena``.
        arena: the simulated world holding every drone.
    """

    def __init__(self, peers: list[Any], arena: World, p2p: P2PHub | None = None) -> None:
        self.peers = peers
        self.world = arena
        self.clock = peers[0].clock
        self.p2p = p2p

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

    def fly_onboard(self, limit_s: float, step_ns: int = 5_000_000, seeds: list[int] | None = None) -> dict[str, Any]:
        """Start every drone's app (``btseek.seed`` from ``seeds``, then ``btseek.run = 1``, as a cflib script would)
        and step the arena on its own clock, a :class:`bt_seek.SimClock`, until every app's run is over and every
        drone is down, or ``limit_s``: ``cfsim --drones N --onboard`` faster than real time, with nothing on the
        links (tests). The report (:meth:`report`)."""
        clock = self.clock
        if not hasattr(clock, "advance_ns"):
            raise BtSeekError("fly_onboard steps the drones' clock itself: give the peers a bt_seek.SimClock")
        for k, p in enumerate(self.peers):
            if seeds is not None:
                p._write_param(p._param_by_name["btseek.seed"], seeds[k])
            p._write_param(p._param_by_name["btseek.run"], 1)
        for _ in range(int(limit_s * 1e9 / step_ns)):
            clock.advance_ns(step_ns)
            for p in self.peers:
                p.step(clock.now())
            if all(p.onboard.end_name not in (None, "", "none") and p.world.landed for p in self.peers):
                break
        return self.report()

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
                                             if d["distance_to_source_m"] is not None), default=None),
                "p2p": self.p2p.report() if self.p2p is not None else None}

    def write_record(self, folder: Path) -> None:
        """``peer.json`` (every drone's report), ``setpoints-K.csv`` per drone K and, on board, ``p2p.csv`` into
        ``folder``."""
        import json

        try:
            folder.mkdir(parents=True, exist_ok=True)
            for k, p in enumerate(self.peers):
                rows = ["t,kind,vx,vy,yaw_rate_deg_s,z"] + [
                    f"{sp.t:.6f},{sp.kind},{sp.vx:.4f},{sp.vy:.4f},{sp.yaw_rate:.3f},{sp.z:.4f}" for sp in p.setpoints]
                write_atomic(folder / f"setpoints-{k}.csv", "\n".join(rows) + "\n")
            if self.p2p is not None:
                write_atomic(folder / "p2p.csv", self.p2p.csv())
            write_atomic(folder / "peer.json", json.dumps(self.report(), indent=2) + "\n")
        except OSError as exc:
            raise BtSeekError(f"cfsim --out {folder}: cannot write the record ({exc.strerror or exc})") from None


def swarm_for_tree(tree: str | Path, drones: int, *, seed: int | None = None, overrides: list[str] | None = None,
                   scenario: str | None = None, onboard: bool = False, host: str = "127.0.0.1", port: int = 19850,
                   **kwargs: Any) -> SwarmPeer:
    """``drones`` peers flying in one arena that ``tree``'s scenario describes (with ``scenario.drones`` set to
    ``drones``), on ports ``port``, ``port + 1``, ... (or free ones, with port 0); with ``onboard``, each running
    the tree's app, the apps talking over :class:`P2PHub`."""
    from . import CrazyfliePeer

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
    if onboard:
        from bt_seek import onboard_flight
    peers: list[Any] = []
    try:
        for k, view in enumerate(views):
            p = CrazyfliePeer(view if k == 0 else _Seat(arena, view), binding, sensor_rate_hz=sensor.rate_hz,
                              seed=tf.run["seed"], host=host, port=port + k if port else 0, drone=k,
                              onboard=onboard_flight(tf) if onboard else None, **kwargs)
            if k:
                p.rng = np.random.default_rng([tf.run["seed"], k])  # the faults' draws: drone k's own
            peers.append(p)
    except BaseException:
        for p in peers:
            p.close()
        raise
    hub = None
    if onboard:  # the apps' peer-to-peer radio, as the simulation's swarm has it (scenario.radio)
        section = tf.scenario.sub("radio") if "radio" in tf.scenario else None
        hub = P2PHub(peers, RadioSettings.parse(section), tf.run["seed"])
        for p in peers:
            p.p2p = hub
    return SwarmPeer(peers, arena, hub)
