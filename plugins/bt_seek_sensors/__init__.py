"""bt-seek's built-in sensors: light (BH1750), heat (HDC2010 near a fire), BLE RSSI and packet rate.

Registered in the ``bt_seek.sensors`` entry-point group; each uses only
bt-seek's public API. The numbers in the models come from the paper's
published measurements (see ``../shared/seed-data/README.md`` in the
development checkout); each says where it came from.
"""
