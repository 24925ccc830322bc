"""Where :class:`bt_seek.CForm` was defined before 0.4: it is a plugin contract, and lives in
:mod:`bt_seek.contracts.cform` (plugins import it from ``bt_seek``). This name stays, the same class."""

from __future__ import annotations

from ...contracts.cform import CForm

__all__ = ["CForm"]
