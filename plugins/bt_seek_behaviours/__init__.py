"""bt-seek's built-in behaviours: run-and-tumble source seeking (the paper's Algorithm 1).

Registered in the ``bt_seek.behaviours`` entry-point group like any
third-party plugin; this package uses only bt-seek's public API.
"""
