"""Parameter declarations: name, type, default, unit, range, description.

Each behaviour, sensor and world declares its parameters once, as a tuple of
:class:`Param`. The tree loader, ``--set`` overrides, ``bt-seek list`` and the
docs all read that one declaration, so a parameter cannot be documented one
way and checked another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .errors import BtSeekError

_TYPE_NAMES = {float: "number", int: "integer", bool: "true/false", str: "text"}


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    Attributes:
        name: the key users write in tree files and ``--set``.
        type: ``float``, ``int``, ``bool`` or ``str``.
        default: value used when the tree file does not set it; ``None`` makes it required.
        unit: SI unit (or ``deg`` where users type degrees), shown in docs and errors.
        description: one sentence saying what it changes.
        min, max: inclusive bounds for numbers.
        choices: the allowed values for text parameters.
        optional: ``None`` is a valid value (the default then is ``None``).
    """

    name: str
    type: type
    default: Any = None
    unit: str = ""
    description: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    optional: bool = False

    @property
    def required(self) -> bool:
        """True when a value must be given: no default, and ``None`` is not allowed."""
        return self.default is None and not self.optional

    def coerce(self, value: Any, where: str | None = None) -> Any:
        """Check ``value`` against the declaration and return it converted.

        Integers are accepted where numbers are expected; nothing else is
        converted silently (``"0.2"`` is not a number here, ``1`` is not true).
        """
        label = where or self.name
        if value is None and self.optional:
            return None
        kind = _TYPE_NAMES.get(self.type, self.type.__name__)
        if self.type is float:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if ok:
                value = float(value)
                ok = math.isfinite(value)
        elif self.type is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, self.type)
        if not ok:
            hint = ""
            if isinstance(value, str) and self.type in (float, int):
                try:
                    float(value)
                    hint = f" (YAML reads {value} as text: write it with a decimal point, e.g. 1.0e6)"
                except ValueError:
                    pass
            if self.type is bool and isinstance(value, str) and value.lower() in ("yes", "no", "on", "off"):
                hint = " (tree files read YAML 1.2, where only true and false are booleans)"
            kind = "true or false" if self.type is bool else f"a finite {kind}" if self.type in (float, int) \
                else f"a {kind}"
            raise BtSeekError(f"'{label}' must be {kind}{self._unit()}, not {value!r}{hint}")
        if self.min is not None and value < self.min:
            raise BtSeekError(f"'{label}' = {value!r} is below its minimum {self.min}{self._unit()}"
                              f" (range {self._range()})")
        if self.max is not None and value > self.max:
            raise BtSeekError(f"'{label}' = {value!r} is above its maximum {self.max}{self._unit()}"
                              f" (range {self._range()})")
        if self.choices is not None and value not in self.choices:
            raise BtSeekError(f"'{label}' = {value!r} is not allowed", choices=self.choices,
                              wrong=str(value))
        return value

    def _unit(self) -> str:
        return f" ({self.unit})" if self.unit else ""

    def _range(self) -> str:
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"{lo}..{hi}"

    def describe(self) -> str:
        """A one-line description for listings: ``name (type, unit) = default: text``."""
        bits = [_TYPE_NAMES.get(self.type, self.type.__name__)]
        if self.unit:
            bits.append(self.unit)
        if self.min is not None or self.max is not None:
            bits.append(self._range())
        default = "required" if self.required else repr(self.default)
        return f"{self.name} ({', '.join(bits)}) = {default}: {self.description}"



def resolve_options(params: tuple[Param, ...], options: dict[str, Any] | None, owner: str) -> dict[str, Any]:
    """``options`` checked against the declaration: unknown keys refused, missing ones filled from the
    defaults, every value checked for type and range. Errors name ``owner`` (``sensor 'voc'``) and the key.

    Values that already passed a :class:`Param` (read from a tree file) pass again unchanged."""
    from .errors import close_matches

    options = dict(options or {})
    known = {p.name: p for p in params}
    for key in options:
        if key not in known:
            close = close_matches(str(key), known)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise BtSeekError(f"{owner} has no option '{key}'{hint} (valid: {', '.join(known) or 'none'})")
    out: dict[str, Any] = {}
    for p in params:
        if p.name in options:
            try:
                out[p.name] = p.coerce(options[p.name])
            except BtSeekError as exc:
                raise BtSeekError(f"{owner}: {exc.message}") from None
        elif p.required:
            raise BtSeekError(f"{owner} needs option '{p.name}' ({p.describe()})")
        else:
            out[p.name] = p.default
    return out
