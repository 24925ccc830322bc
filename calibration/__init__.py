"""Calibration against the paper's published measurements (development only).

Reads ``../shared/seed-data`` (see its README), fits the sensor models and
draws the figures in ``docs/sensors.md``. bt-seek itself never needs these
files: the fitted numbers are written into the sensor plugins.
"""
