"""``python -m bt_seek``: the ``bt-seek`` command."""

from .cli import main

main()
