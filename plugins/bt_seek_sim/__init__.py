"""The pymunk simulation world, bt-seek's default world.

Registered in the ``bt_seek.worlds`` entry-point group as ``sim``; uses only
bt-seek's public API.
"""
