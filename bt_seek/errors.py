"""Every exception type bt-seek defines, in one place.

Every mistake in a tree file, a command line or a plugin name becomes a
:class:`BtSeekError` that knows where it happened (file and line) and what the
valid choices were, so the CLI can print one line a person can act on and exit
with status 2 (:class:`PluginError` and :class:`NotCompilable` are kinds of it).
A world that can no longer fly safely raises :class:`WorldFault` (exit status 3),
and a run it ended is a :class:`RunFault`. Anything else that escapes is a bug
in bt-seek or in a plugin.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any


class BtSeekError(Exception):
    """A user-facing error: one line, with its location and the valid choices.

    Args:
        message: what is wrong, in the user's terms.
        file: the file the problem is in, if any.
        line: 1-based line in ``file`` where it applies, if known.
        column: 1-based column on that line, if known.
        choices: the valid alternatives; close matches to ``wrong`` are put first.
        wrong: the value the user typed, used to rank ``choices``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        column: int | None = None,
        choices: Iterable[str] | None = None,
        wrong: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.column = column if line else None
        self.choices = sorted(set(choices)) if choices is not None else None
        self.wrong = wrong
        super().__init__(self.format())

    def located(self, file: str | None, line: int | None = None, column: int | None = None) -> BtSeekError:
        """Return this error with a location filled in where it had none. A negative line is a value given on
        the command line (``--set``, :data:`bt_seek.section.FROM_CLI`): the location is ``--set``, not a line."""
        if line is not None and line < 0:
            file, line, column = "--set", None, None
        if self.file is None and file is not None:  # a file and its line come as a pair
            self.file = file
            if self.line is None:
                self.line = line
                self.column = column if line else None
        self.args = (self.format(),)
        return self

    def format(self) -> str:
        """The one-line message: location, what is wrong, close matches and the valid choices."""
        where = ""
        if self.file:
            where = f"{self.file}: "
            if self.line and self.line > 0:
                where = f"{self.file}:{self.line}:{self.column}: " if self.column else f"{self.file}:{self.line}: "
        text = where + self.message
        if self.choices is not None:
            close = close_matches(self.wrong, self.choices) if self.wrong else []
            if close:
                text += f"; did you mean {' or '.join(repr(c) for c in close)}?"
            text += f" (valid: {', '.join(self.choices) if self.choices else 'none installed'})"
        return text

    def __str__(self) -> str:
        return self.format()


def close_matches(word: str, choices: Iterable[str], n: int = 3) -> list[str]:
    """The choices that look like ``word``, best first (case-insensitive)."""
    by_lower = {c.lower(): c for c in choices}
    hits = difflib.get_close_matches(word.lower(), list(by_lower), n=n, cutoff=0.6)
    return [by_lower[h] for h in hits]


class PluginError(BtSeekError):
    """A plugin misbehaved during a run: it raised, or gave a reading that is not a number.

    The message names the plugin, its distribution and version, and what it did; the CLI prints it on
    one line and exits with status 2, and the run's record is complete up to it (outcome
    ``plugin_error``)."""


class ReadingError(PluginError):
    """A sensor model's ``sample()`` gave something that is not a number (raised by
    :meth:`bt_seek.FieldModel.read`). The message says what it gave and when; ``where`` is the ``file:line``
    of the ``sample()`` that gave it. The runner adds the sensor's name and distribution."""

    def __init__(self, message: str, where: str | None = None) -> None:
        super().__init__(message)
        self.where = where


class BtSeekWarning(UserWarning):
    """Something in a tree file that works but is seldom meant (a shared parameter that behaviours take with
    different meanings); the message says what to write instead."""


class BtSeekDeprecationWarning(DeprecationWarning):
    """Something a plugin or a tree written to an earlier bt-seek does that still works, but will not:
    the message names what to write instead. The CLI shows these (Python hides other DeprecationWarnings)."""


def warn_deprecated_at(cls: type, message: str) -> None:
    """A :class:`BtSeekDeprecationWarning` at the line that defines ``cls`` (a plugin's class, where the fix goes)."""
    import inspect
    import warnings

    try:
        _, line = inspect.getsourcelines(cls)
        file = inspect.getsourcefile(cls) or "?"
    except (OSError, TypeError):
        file, line = "?", 0
    warnings.warn_explicit(message, BtSeekDeprecationWarning, file, line)


class NotCompilable(BtSeekError):
    """The tree (or its world or sensor) has a part with no compiled or batch form; the message
    names the node or the part. The batch engine's callers fall back to the reference engine."""


class WorldFault(RuntimeError):
    """A world can no longer fly the tree safely: link lost, stale sensor, low battery, no deck.

    The runner ends the run on it (outcome ``fault``), lands the robot through
    :meth:`bt_seek.World.close`, writes the record, and the CLI prints the message on
    one line and exits with status 3.
    """


class RunFault(WorldFault):
    """A run that a :class:`WorldFault` ended; carries the result (the record is complete)."""

    def __init__(self, message: str, result: Any) -> None:
        super().__init__(message)
        self.result = result


class Diagnostics:
    """Where the readers and the builder report problems in a tree file: one channel for all of them.

    Running a tree stops at the first problem (``collect=False``: :meth:`report` raises it);
    ``bt-seek validate`` keeps going (``collect=True``) and lists them all, each once, in file
    order.

    Args:
        collect: keep every problem instead of raising the first.
    """

    def __init__(self, collect: bool = False) -> None:
        self.collect = collect
        self._problems: dict[str, BtSeekError] = {}

    def report(self, problem: BtSeekError) -> None:
        """Note ``problem``; raise it at once unless collecting. The same problem twice counts once."""
        if not self.collect:
            raise problem
        self._problems.setdefault(problem.format(), problem)

    @property
    def problems(self) -> list[BtSeekError]:
        """Every problem reported, in the order of file, line and column."""
        return sorted(self._problems.values(), key=lambda e: (e.file or "", e.line or 0, e.column or 0))

    def __len__(self) -> int:
        return len(self._problems)
