"""The ``bt-seek`` command: its subcommands (:mod:`bt_seek.cli.commands`) and the plugin scaffold
(:mod:`bt_seek.cli.scaffold`)."""

from .commands import main

__all__ = ["main"]
