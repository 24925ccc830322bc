"""The plugin's own tests: the contract checker, and the field it models."""

import pytest

from bt_seek import check_sensor
from bt_seek_co2 import Co2


def test_co2_conforms_to_the_sensor_contract():
    report = check_sensor(Co2)
    assert report.ok, report.problems


def test_the_excess_halves_at_length():
    model = Co2({p.name: p.default for p in Co2.params}).sim_binding()
    at_source = model.expected(0.0, 0.0, 0.3, (0.0, 0.0, 0.0))
    at_length = model.expected(0.5, 0.0, 0.3, (0.0, 0.0, 0.0))
    assert at_source == pytest.approx(2420.0)
    assert at_length - 420.0 == pytest.approx((at_source - 420.0) / 2)
