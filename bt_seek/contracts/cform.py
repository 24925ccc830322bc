"""What a behaviour's C form is: the public type a plugin declares it with.

A behaviour's C form is derived from its Python (:mod:`bt_seek.engines.c.derive`); one whose Python is outside the
subset that derives can name a hand-written one, as it names its batch form: ``c_form = ".c_forms:RUN"`` (a
:class:`CForm` in its own package). ``bt-seek export --format c`` writes it into the tree's C once per behaviour,
with a parameter struct and a state struct for each node that uses it. ``docs/onboard.md`` documents the C
a form may use (``bt_seek.h``: the inputs, the perception, the commands, the clock helpers, the
random streams).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CForm:
    """A behaviour's C form.

    The C in ``initialise`` and ``update`` are function bodies. They see ``c`` (a ``bt_seek_ctx *``:
    ``c->in`` the inputs, ``c->pc`` the perception, ``c->keys`` the written blackboard keys, and the
    commands ``bt_cmd_velocity``, ``bt_cmd_stop``, ``bt_cmd_take_off``, ``bt_cmd_land``, ``bt_declare``),
    ``p`` (the node's parameters, one field per declared :class:`~bt_seek.Param`: float as ``bt_real``,
    int as ``int32_t``, bool as ``uint8_t``, a string with choices as the index of its value, with a
    ``<NAME>_<PARAM>_<CHOICE>`` constant for each) and ``st`` (the node's state). ``update`` returns a
    status (``BT_RUNNING``, ``BT_SUCCESS``, ``BT_FAILURE``).

    Attributes:
        name: the C identifier its functions and structs are prefixed with (the behaviour's name).
        update: the body of its tick.
        initialise: the body run when the node starts (a tick from any status but RUNNING).
        state: the members of its state struct (C declarations), kept per node between ticks.
        stream: the names of its random stream, as it passes them to ``context.rng()``, the node's name
            left out (it is appended, as the reference appends ``self.name``); the state gets a
            ``bt_seek_rng rng`` seeded as the reference's stream, so the draws are the same numbers.
        keys: blackboard keys it reads or writes beyond the perception, as (name, C type, initial value);
            leaves that name the same key share it, as reference nodes share the blackboard.
        types: C type definitions it needs in the tree's header (written once per tree, however many
            forms give the same text).
        helpers: C functions it shares with other forms (written once per tree, likewise).
        setup: the body run once when the tree starts (``on_setup``'s first values), after the state is zeroed; it
            sees ``p`` and ``st`` only.
        team_keys: the shared keys it reads from the team (``bt_team_value(c, k, BT_SHARE_<key>)``; the tree's
            header defines each ``BT_SHARE_<key>`` as the key's index in the tree's shares, -1 where none shares it).
    """

    name: str
    update: str
    initialise: str = ""
    state: str = ""
    stream: tuple[str, ...] | None = None
    keys: tuple[tuple[str, str, str], ...] = ()
    types: str = ""
    helpers: str = ""
    setup: str = ""
    team_keys: tuple[str, ...] = ()
