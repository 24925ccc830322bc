"""A swarm's radio in a batch: :class:`bt_seek.radio.Radio`'s channel for every episode at once.

The batch engine's swarm rows are drones (drone k of episode e at row e N + k). After each tick every drone whose flight
has not ended broadcasts its tree's shares (read from its C state, each rounded to float32 as the packet carries it);
before the next, each drone's team (what it last heard from each other drone, and when that was sent) is written into
its C state, where ``SeekBehaviour.heard`` and ``heard_age`` read it as derived C. The channel is the reference's,
rule for rule: a packet reaches the drones within ``range_m`` of its sender after ``latency_s`` unless it is lost (each
receiver apart, with probability ``loss``), and a drone over its ``budget_hz`` (a token bucket one second deep) has the
rest dropped. The loss draws are the reference's too: one stream per episode (``stream(seed, "radio")``), N uniforms
a packet sent, in the drones' order, whether or not they are heard, so an episode's radio is the reference's episode's.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from ..radio import TEAM_MAX, RadioSettings

#: The most values a packet carries (the C's ``BT_SEEK_SHARES_MAX``).
SHARES_MAX = 11


class BatchRadio:
    """The channels of a batch's swarm episodes (``rows`` = episodes x ``team``)."""

    def __init__(self, settings: RadioSettings, seeds: list[int], team: int) -> None:
        from ..rng import stream

        self.s, self.team = settings, team
        rows = len(seeds) * team
        self.sent_ns = np.full((rows, TEAM_MAX), -1, dtype=np.int64)  # what each drone last heard from drone k
        self.values = np.full((rows, TEAM_MAX, SHARES_MAX), np.nan)
        self.tokens = np.full(rows, max(1.0, settings.budget_hz))
        self.last_t = np.zeros(rows)
        # the loss draws matter only where a packet can be lost; the reference's stream, one per episode
        self.rngs = [stream(seed, "radio") for seed in seeds] if settings.loss > 0 else None
        self.queue: list[tuple[float, int, np.ndarray, np.ndarray]] = []  # (arrival, sent_ns, heard, values)

    def compact(self, keep: np.ndarray) -> None:
        """Keep the rows ``keep`` (whole episodes, in order)."""
        self.sent_ns, self.values = self.sent_ns[keep], self.values[keep]
        self.tokens, self.last_t = self.tokens[keep], self.last_t[keep]
        if self.rngs is not None:
            self.rngs = [self.rngs[int(r) // self.team] for r in keep[::self.team]]
        self.queue = [(a, s, heard[keep], v[keep]) for a, s, heard, v in self.queue]

    def deliver(self, t: float, machine: Any) -> None:
        """The packets that arrived by ``t`` (in the order they were sent), then every drone's team into its C state."""
        n = self.team
        while self.queue and self.queue[0][0] <= t:
            _, sent_ns, heard, values = self.queue.pop(0)
            for j in range(min(n, TEAM_MAX)):  # sender j: its row in each episode is e n + j
                rows = np.flatnonzero(heard[:, j])
                if rows.size:
                    self.sent_ns[rows, j] = sent_ns
                    self.values[rows, j] = values[(rows // n) * n + j]
        lib = machine.libc.lib
        lib.bt_seek_team_many(ctypes.c_void_p(machine.states.ctypes.data), machine.words * 8, machine.n,
                              ctypes.c_void_p(self.sent_ns.ctypes.data), ctypes.c_void_p(self.values.ctypes.data))

    def broadcast(self, t: float, t_ns: int, sending: np.ndarray, machine: Any, x: np.ndarray, y: np.ndarray) -> None:
        """Every drone ``sending`` broadcasts its shares at ``t`` from where it is (``x``, ``y``)."""
        if not sending.any():
            return
        n, s = self.team, self.s
        rows = len(sending)
        values = np.empty((rows, SHARES_MAX))
        machine.libc.lib.bt_seek_shared_many(ctypes.c_void_p(machine.states.ctypes.data), machine.words * 8, rows,
                                             ctypes.c_void_p(values.ctypes.data))
        depth = max(1.0, s.budget_hz)
        self.tokens[sending] = np.minimum(depth, self.tokens[sending] + (t - self.last_t[sending]) * s.budget_hz)
        self.last_t[sending] = t
        on_air = sending & (self.tokens >= 1.0)
        self.tokens[on_air] -= 1.0
        lost = np.zeros((rows, n), dtype=bool)  # lost[sender row, receiver drone]
        if self.rngs is not None:
            for e in np.flatnonzero(sending.reshape(-1, n).any(axis=1)).tolist():
                senders = np.flatnonzero(sending[e * n:(e + 1) * n]) + e * n
                lost[senders] = self.rngs[e].random((len(senders), n)) < s.loss
        px, py = x.reshape(-1, n), y.reshape(-1, n)
        near = np.hypot(px[:, :, None] - px[:, None, :], py[:, :, None] - py[:, None, :]) <= s.range_m  # [e, i, j]
        heard = on_air.reshape(-1, n)[:, :, None] & near & ~lost.reshape(-1, n, n) & ~np.eye(n, dtype=bool)
        # heard[e, i, j]: receiver j heard sender i; kept by receiver row: [e n + j, i]
        self.queue.append((t + s.latency_s, t_ns, heard.transpose(0, 2, 1).reshape(rows, n).copy(), values))
