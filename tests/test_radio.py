"""The peer-to-peer radio model (bt_seek.radio): a packet's size, the budget, the loss, the range, the latency,
determinism and bounded memory; the shares' packets and malformed ones."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from bt_seek.errors import BtSeekError
from bt_seek.radio import (DELIVERED, LOST, OUT_OF_RANGE, OVER_BUDGET, P2P_MAX_PAYLOAD, Radio, RadioSettings,
                           check_shares, decode, encode, packet_size)
from bt_seek.section import Section
from bt_seek.sweep.statistics import wilson

SHARES = ("best_signal", "best_x", "best_y")
LINE = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])


def test_a_packet_over_sixty_bytes_is_refused_and_shares_that_cannot_fit_are_refused_before_flying():
    radio = Radio(RadioSettings(), 3, np.random.default_rng(0))
    with pytest.raises(BtSeekError, match="61 bytes.*at most 60"):
        radio.send(0.0, 0, bytes(61), LINE)
    assert radio.send(0.0, 0, bytes(60), LINE)
    check_shares(tuple(f"k{i}" for i in range(11)))  # 3 + 11 x 5 = 58 bytes
    with pytest.raises(BtSeekError) as err:
        check_shares(tuple(f"k{i}" for i in range(12)))
    assert "63 bytes" in str(err.value) and "at most 11 values" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(BtSeekError, match="shared twice"):
        check_shares(("a", "b", "a"))


def test_the_shares_round_trip_as_float32_and_a_malformed_packet_is_no_packet():
    p = encode(2, SHARES, {"best_signal": 31.25, "best_x": 1.1, "best_y": None})
    assert len(p) == packet_size(SHARES[:2]) <= P2P_MAX_PAYLOAD
    sender, values = decode(p, SHARES)
    assert sender == 2 and values["best_signal"] == 31.25 and values["best_x"] == pytest.approx(1.1, abs=1e-6)
    assert "best_y" not in values  # not known: not sent
    assert decode(p[:-1], SHARES) is None and decode(p + b"\0", SHARES) is None and decode(b"", SHARES) is None
    assert decode(bytes([9]) + p[1:], SHARES) is None  # another version
    assert decode(struct.pack("<BBBBf", 1, 0, 1, 7, 1.0), SHARES) is None  # an index no share has
    assert decode(struct.pack("<BBBBf", 1, 0, 1, 0, math.nan), SHARES) is None
    assert decode(struct.pack("<BBBBfBf", 1, 0, 2, 0, 1.0, 0, 2.0), SHARES) is None  # one value twice
    rng = np.random.default_rng(1)
    for _ in range(2000):  # any bytes: a packet or None, never an exception
        blob = rng.integers(0, 256, rng.integers(0, 70)).astype(np.uint8).tobytes()
        out = decode(blob, SHARES)
        assert out is None or (isinstance(out[0], int) and set(out[1]) <= set(SHARES))


def test_a_drone_over_its_budget_has_the_rest_dropped():
    radio = Radio(RadioSettings(budget_hz=10.0), 2, np.random.default_rng(0))
    sent = [radio.send(k * 0.01, 0, b"x", LINE[:2]) for k in range(300)]  # 100 Hz for 3 s
    # a bucket of one second's budget, refilled at 10 a second: 10 + 3 s x 10
    assert sum(sent) == pytest.approx(10 + 30, abs=1)
    assert radio.dropped[0] == 300 - sum(sent) and radio.sent[0] == sum(sent)
    assert sum(o == OVER_BUDGET for *_, o, _ in radio.take_log()) == radio.dropped[0]


def test_loss_range_and_latency():
    radio = Radio(RadioSettings(loss=0.3, range_m=2.0, latency_s=0.02), 3, np.random.default_rng(5))
    n = 4000
    got = []
    for k in range(n):
        t = k * 0.1
        assert radio.send(t, 0, encode(0, SHARES, {"best_signal": float(k)}), LINE)
        early = radio.receive(t + 0.019)  # this packet not yet: it arrives 0.02 s after it is sent
        assert all(p.sent_t < t - 1e-9 for p in early)
        got += early
    got += radio.receive(n * 0.1)
    assert {p.receiver for p in got} == {1}  # drone 2 is 5 m off, beyond the 2 m range
    assert all(p.arrival_t == pytest.approx(p.sent_t + 0.02) for p in got)
    assert [decode(p.payload, SHARES)[1]["best_signal"] for p in got] == sorted(
        decode(p.payload, SHARES)[1]["best_signal"] for p in got)  # in order of sending
    lo, hi = wilson(n - len(got), n)
    assert lo <= 0.3 <= hi  # the loss rate within its 95 % interval
    outcomes = [o for *_, o, _ in radio.take_log()]
    assert outcomes.count(OUT_OF_RANGE) == n and outcomes.count(DELIVERED) == len(got)
    assert outcomes.count(LOST) == n - len(got)


def test_a_channel_is_a_function_of_its_seed_whatever_the_drones_positions():
    def run(seed, far):
        radio = Radio(RadioSettings(loss=0.5), 3, np.random.default_rng(seed))
        pos = LINE * (100.0 if far else 1.0)
        out = []
        for k in range(200):
            radio.send(k * 0.1, k % 3, bytes([k % 256]), pos)
            out.append([(p.sender, p.receiver, p.payload) for p in radio.receive(k * 0.1 + 0.01)])
        return out, radio.rng.random()

    assert run(4, False) == run(4, False)
    assert run(4, False) != run(5, False)
    assert run(4, False)[1] == run(4, True)[1]  # the same draws, heard or not


def test_the_log_is_bounded_and_says_what_it_dropped():
    radio = Radio(RadioSettings(budget_hz=1000.0), 8, np.random.default_rng(0), log_limit=100)
    for k in range(50):
        radio.send(k * 0.01, 0, b"x", np.zeros((8, 2)))
    assert len(radio.log) == 100 and radio.log_dropped == 50 * 7 - 100
    radio.receive(10.0)
    assert radio.in_flight == []


def test_the_settings_are_read_from_a_section_and_bad_ones_name_the_key_and_the_line():
    s = RadioSettings.parse(Section({"loss": 0.3, "range_m": 8}, file="s.yaml", line=3,
                                    key_lines={"loss": 4, "range_m": 5}, where="radio"))
    assert (s.loss, s.range_m, s.latency_s) == (0.3, 8.0, 0.005)
    with pytest.raises(BtSeekError) as err:
        RadioSettings.parse(Section({"los": 0.3}, file="s.yaml", line=3, key_lines={"los": 4}, where="radio"))
    assert "s.yaml:4" in str(err.value) and "loss" in str(err.value)
    with pytest.raises(BtSeekError) as err:
        RadioSettings.parse(Section({"loss": 1.5}, file="s.yaml", line=3, key_lines={"loss": 6}, where="radio"))
    assert "s.yaml:6" in str(err.value)
    with pytest.raises(BtSeekError, match="1 to 255 drones"):
        Radio(RadioSettings(), 0, np.random.default_rng(0))
