"""The per-run blackboard: what the robot perceives, written by the runner.

py_trees' blackboard is process-global, so each run gets its own namespace,
cleared when the run starts and when it ends. The runner writes the keys in
:data:`PERCEPTION_KEYS` every tick; behaviours read them through clients they
register in ``setup()``, and a few write decision state (``signal_prev``).
"""

from __future__ import annotations

import itertools

import py_trees

#: Keys the runner writes every tick, with what they hold.
PERCEPTION_KEYS: dict[str, str] = {
    "t": "time on the run's clock (s)",
    "signal": "latest raw sensor reading (sensor units), None before the first",
    "signal_filtered": "moving average of the last `window` readings, None before the first",
    "signal_filtered_min": "the lowest `signal_filtered` so far in this run, None before the first reading",
    "signal_filtered_first": "the first `signal_filtered` of this run (the take-off reading), None before it",
    "signal_seq": "count of readings so far (increments with each new one)",
    "ranges": "range beams by direction (m), None where out of range",
    "pose": "pose estimate (bt_seek.Pose)",
    "flying": "True while airborne at the flight height",
    "landed": "True while on the ground (before take-off and after landing)",
    "battery": "the charge left, a fraction (1 full, 0 empty); None where the world does not know it",
    "team": "a swarm's other drones, as the radio last brought them: {drone: {key: value, ..., 'age_s': seconds since "
            "it was sent}}, each drone's latest packet of what its behaviours share; {} before any arrives; None for "
            "one drone",
}
#: Keys behaviours write to remember decisions.
DECISION_KEYS: dict[str, str] = {
    "signal_prev": "filtered signal at the previous run-or-tumble decision",
    "declared": "True once the source has been declared",
    "action": "the last motion behaviour started (run, tumble, avoid, settle, ...)",
}

#: Every key the runner provides: what it writes each tick, and the decision keys it starts as None/False.
PROVIDED_KEYS: frozenset[str] = frozenset(PERCEPTION_KEYS) | {"signal_prev", "declared"}

_counter = itertools.count()


def new_namespace() -> str:
    """A fresh namespace for one run (unique within the process)."""
    return f"/bt_seek_run{next(_counter)}"


def clear_namespace(namespace: str) -> None:
    """Forget every key of ``namespace`` (and its py_trees metadata): the run is over."""
    storage = py_trees.blackboard.Blackboard.storage
    prefix = namespace + "/"
    for key in [k for k in storage if k.startswith(prefix)]:
        del storage[key]
    py_trees.blackboard.Blackboard.metadata = {
        k: v for k, v in py_trees.blackboard.Blackboard.metadata.items() if not k.startswith(prefix)
    }
