"""How a run ends: the outcome rules and the landing limit, one home for every engine.

The reference runner (``bt_seek.run``), the batch engine and the C back end (``bt_seek.engines``) all judge an
episode by these rules, so they sit below both (docs/architecture.md): a run's loop says how it ended, the first
declaration says where, and :func:`judge` gives the outcome.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Once the tree has ended, the runner gives the robot at most this long to land (s).
LANDING_LIMIT_S = 60.0


@dataclass
class DeclaredAt:
    """Where and when the source was declared.

    Attributes:
        t: since the run started (s).
        distance: the true distance to the source then (m), ``None`` where the world has no truth.
        success_radius: the scenario's success radius (m), ``None`` likewise.
    """

    t: float
    distance: float | None
    success_radius: float | None



@dataclass(frozen=True)
class Verdict:
    """The judge's reading of how a run ended.

    Attributes:
        outcome: ``found``, ``false_declaration``, ``declared`` (no ground truth to judge it),
            ``tree_success`` / ``tree_failure`` (the root ended the mission), ``landed``,
            ``battery`` (the world landed the robot when its flight-time budget ran out),
            ``timeout``, ``replayed`` (a log-driven replay came to the log's end), ``fault``,
            ``interrupted``, ``plugin_error`` (a plugin raised or gave a reading that is not a number)
            or ``error`` (bt-seek itself raised).
        found: the source was declared within the success radius.
        false_declaration: it was declared outside it.
    """

    outcome: str
    found: bool
    false_declaration: bool


def judge(end: str, declared: DeclaredAt | None) -> Verdict:
    """The outcome of a run from how its loop ended (``end``) and its declaration, if any.

    A pure function: the same inputs give the same verdict. A fault or an error wins over
    a declaration (the robot was stopped, whatever it had claimed); a declaration is judged
    against the true source where the world knows it.
    """
    if end in ("fault", "error", "plugin_error"):
        return Verdict(end, False, False)
    if declared is not None:
        if declared.distance is None or declared.success_radius is None:
            return Verdict("declared", False, False)
        found = declared.distance <= declared.success_radius
        return Verdict("found" if found else "false_declaration", found, not found)
    return Verdict(end, False, False)
