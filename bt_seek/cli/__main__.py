"""``python -m bt_seek.cli``: the ``bt-seek`` command."""

from .commands import main

main()
