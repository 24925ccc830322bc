"""The sensor models against the paper's real measurements (../shared/seed-data).

Each test states the statistic, its tolerance and why; each is also run with a key parameter
set wrong, to show the comparison would catch it. Thresholds come from calibration/fit.py
(``python -m calibration.fit`` prints every statistic).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from calibration import fit
from calibration.seeddata import ble_records, flights, manual_temperatures, seed_dir
from bt_seek_sensors.ble import PRESETS
from bt_seek_sensors.heat import HANDHELD
from bt_seek_sensors.light import H_M, K_LUX_M2, REL_NOISE
from bt_seek_sim import ranger

ROOT = seed_dir()
if ROOT is None:
    if os.environ.get("CI"):
        pytest.fail("the seed data must be present in CI (../shared/seed-data)", pytrace=False)
    pytest.skip("no seed data here (set BT_SEEK_SEED_DATA to run these)", allow_module_level=True)

pytestmark = pytest.mark.filterwarnings("ignore:loadtxt")

SENSORS_MD = " ".join((Path(__file__).resolve().parents[1] / "docs" / "sensors.md").read_text().split())


def quoted(text: str) -> bool:
    """Whether docs/sensors.md states ``text`` (whitespace as in running text): its figures are what the
    calibration measures, checked here, never typed apart from it."""
    return " ".join(text.split()) in SENSORS_MD


@pytest.fixture(scope="module")
def ble():
    return ble_records(ROOT)


@pytest.fixture(scope="module")
def all_flights():
    return flights(ROOT)


# -- BLE: each recording must look like a draw from the model at its distance ---------------------
# 95 % intervals from 100 simulated recordings of the same length at the same distance; with
# shadowing and fading the real files should fall inside about 95 % of the time. 85 % leaves room
# for 21-29 files per board (binomial sd about 4-5 %).

@pytest.mark.parametrize("board", sorted(PRESETS))
def test_ble_rate_and_rssi_versus_distance(ble, board):
    c = fit.ble_coverage(board, ble, sims=100)
    assert c.files >= 20
    assert c.rate_inside >= 0.85, c
    assert c.rssi_inside >= 0.85, c
    assert quoted(fit.ble_row(c)), f"docs/sensors.md should have the row {fit.ble_row(c)}"


@pytest.mark.parametrize("board,wrong", [
    ("dev_board", {"n": 2.0}),             # path loss exponent doubled
    ("dev_board", {"r50": -74.0}),         # detection curve 6 dB off
    ("dev_board", {"shadow_sd": 0.0}),     # no shadowing: too little spread between repeats
    ("small_board", {"p0": -52.0}),        # 9 dB too strong
])
def test_ble_comparison_catches_a_wrong_parameter(ble, board, wrong):
    c = fit.ble_coverage(board, ble, {**PRESETS[board], **wrong}, sims=40)
    assert min(c.rate_inside, c.rssi_inside) < 0.85, c


# -- heat: the hand-held records (field and lag), and the noise seen in flight --------------------

@pytest.fixture(scope="module")
def trial3():
    return manual_temperatures(ROOT)[3]


def test_heat_field_and_lag_reproduce_the_hand_held_records(trial3):
    # the best any (Ta, A, L, tau) can do is the least-squares floor; allow 1.5 times it
    x, floor = fit.heat_best_fit(trial3)
    assert floor < 0.3
    assert fit.heat_manual_rmse(trial3, **HANDHELD) <= 1.5 * floor
    assert quoted(fit.heat_fit_text(x, floor)), f"docs/sensors.md should say {fit.heat_fit_text(x, floor)}"


@pytest.mark.parametrize("wrong", [{"tau": 3.0}, {"tau": 28.0}, {"length": 0.45}, {"amplitude": 16.0},
                                   {"ambient": 15.0}])
def test_heat_comparison_catches_a_wrong_parameter(trial3, wrong):
    _, floor = fit.heat_best_fit(trial3)
    rmse = fit.heat_manual_rmse(trial3, **{**HANDHELD, **wrong})
    assert rmse > 1.5 * floor
    (key, value), = wrong.items()
    name, unit = {"tau": ("τ", "s"), "length": ("L", "m"), "amplitude": ("A", "°C"), "ambient": ("Ta", "°C")}[key]
    assert quoted(f"{name} {value:g} {unit} ({rmse:.2f}") or quoted(f"{name} {value:g} {unit} (RMSE {rmse:.2f} °C)")


def test_heat_reading_noise_matches_flight(all_flights):
    # reading-to-reading spread in the seven heat flights (an upper bound: the drone moves)
    seen = [fit.flight_step_noise(f) for f in all_flights if f.kind == "heat"]
    assert len(seen) == 7
    assert min(seen) <= fit.heat_step_noise() <= max(seen)
    assert fit.heat_step_noise(white=0.16) > max(seen)  # four times the white noise is caught


def test_heat_resolution_matches_the_logs(all_flights):
    import numpy as np
    from bt_seek_sensors.heat import RESOLUTION_C

    steps = np.diff(np.unique(np.concatenate([f.signal[:, 1] for f in all_flights if f.kind == "heat"])))
    assert steps.min() == pytest.approx(RESOLUTION_C, rel=0.01)


# -- light: intensity along the recorded flight paths ---------------------------------------------
# The source's position and the ambient light are unknown in the logs, so they are fitted per
# flight with K and h held at the model's values; what is judged is the rms log error left.

@pytest.fixture(scope="module")
def light_flights(all_flights):
    return [f for f in all_flights if f.kind == "light"]


def test_light_along_the_flight_paths(light_flights):
    assert len(light_flights) == 2
    pooled = fit.light_path_rmse(light_flights, K_LUX_M2, H_M)
    assert pooled <= 0.7
    one, two = (fit.light_path_fit(f)[1] for f in light_flights)
    assert quoted(f"The rms log error is {one:.2f} (trial 1) and {two:.2f} (trial 2), or {pooled:.2f} weighted by "
                  "samples. The test bound is 0.7.")


@pytest.mark.parametrize("k,h", [(4 * K_LUX_M2, H_M), (2 * K_LUX_M2, H_M), (K_LUX_M2, 0.8)])
def test_light_comparison_catches_a_wrong_parameter(light_flights, k, h):
    rmse = fit.light_path_rmse(light_flights, k, h)
    assert rmse > 0.7
    name = f"K × {k / K_LUX_M2:g}" if k != K_LUX_M2 else f"h {h:g} m"
    assert quoted(f"{name} ({rmse:.2f})")


def test_light_noise_and_quantisation(light_flights):
    import numpy as np
    from bt_seek_sensors.light import LUX_STEP

    seen = fit.flight_relative_step_noise(light_flights[0])  # trial 1, about 140 lux
    assert fit.light_step_noise(136.0, REL_NOISE) == pytest.approx(seen, rel=0.25)
    assert fit.light_step_noise(136.0, 2 * REL_NOISE) > 1.25 * seen
    lux = np.concatenate([f.signal[:, 1] for f in light_flights])
    assert np.allclose(lux / LUX_STEP, np.round(lux / LUX_STEP), atol=1e-3)


# -- multiranger: noise versus distance, dropouts and spurious far readings ----------------------

def test_range_noise_versus_distance(all_flights):
    table = fit.range_noise_table(all_flights)
    for centre, sd, n in table:
        assert n > 300
        assert 0.75 <= fit.model_range_noise(centre) / sd <= 1.33, (centre, sd)
    # doubling the noise is caught in the bins where the data are plentiful
    assert fit.model_range_noise(1.25, scale=2.0) / table[4][1] > 1.33


def test_range_dropouts_and_spurious_readings(all_flights):
    far, invalid = fit.range_odd_fractions(all_flights)
    assert ranger.SPURIOUS_FAR == pytest.approx(far, rel=0.3)
    assert ranger.INVALID == pytest.approx(invalid, rel=0.3)


# -- whole flights: the same statistics on the logged and the simulated flights --------------------
# calibration/flight_stats.py computes each statistic the same way on both: the take-off drop and
# its 63 % time, the rise from the in-flight minimum, the step spread and the residual around a 3 s
# moving average. The simulated median over 12 flights of the shipped tree must lie inside the
# logged flights' range.

from calibration import flight_stats  # noqa: E402


@pytest.mark.parametrize("kind", ["heat", "light"])
def test_simulated_flights_look_like_the_logged_ones(kind):
    verdict = flight_stats.compare(ROOT, kind)
    assert set(verdict) == set(flight_stats.HEAT_STATS if kind == "heat" else flight_stats.LIGHT_STATS)
    outside = {k: v for k, v in verdict.items() if not v[3]}
    assert not outside, outside
    table = flight_stats.markdown(kind, verdict)
    assert quoted(table), f"docs/sensors.md should have the table printed by python -m calibration.flight_stats:\n{table}"


@pytest.mark.parametrize("length", [0.3, 0.5, 0.68])
@pytest.mark.slow
def test_the_pooled_flight_fits_are_what_docs_sensors_shows(length):
    row = flight_stats.fit_row(flight_stats.fit_heat_flights(ROOT, length))
    assert quoted(row), f"docs/sensors.md should have the row printed by python -m calibration.flight_stats --fit:\n{row}"


@pytest.mark.parametrize("kind,wrong,caught", [
    ("heat", ("sensor.start_excess=0", "sensor.start_excess_spread=0"), "drop"),  # no warm take-off
    ("heat", ("sensor.plume=0",), "resid"),                                       # no plume
    ("heat", ("sensor.tau=20",), "drop_time"),                                    # the hand-held lag
    ("light", ("sensor.flicker=0", "sensor.waver=0"), "white"),                   # Gaussian noise only
])
def test_flight_statistics_catch_a_wrong_parameter(kind, wrong, caught):
    verdict = flight_stats.compare(ROOT, kind, overrides=wrong)
    assert not verdict[caught][3], verdict


# -- the authors' simulator: the replica against their 20 saved rollouts -----------------------------

@pytest.mark.slow
def test_the_authors_simulator_replica_matches_their_saved_rollouts():
    # seek times of 24 replica episodes against the 20 rollouts' booked times: a two-sample KS test
    # that does not reject, and medians within a quarter of each other (theirs: 16.7 s)
    import numpy as np
    from scipy.stats import ks_2samp

    from bt_seek.run.runner import Runner
    from bt_seek.tree.treefile import load_tree_file
    from conftest import TREES

    theirs = [float(np.load(f)["rollout_t"][-1]) for f in sorted((ROOT / "light_simulation").glob("*.npz"))]
    ours = []
    for seed in range(10000, 10024):
        s = Runner(load_tree_file(TREES / "authors-sim.yaml", seed=seed)).run().summary
        assert s["found"], s["outcome"]
        ours.append(s["declared_time_s"])
    assert len(theirs) == 20
    assert ks_2samp(ours, theirs).pvalue > 0.05
    assert abs(np.median(ours) / np.median(theirs) - 1) < 0.25


@pytest.mark.parametrize("board", sorted(PRESETS))
def test_the_ble_parameters_docs_sensors_shows_are_the_shipped_ones(board):
    p = PRESETS[board]

    def num(v: float, dec: int) -> str:
        return f"{v:.{dec}f}".replace("-", "−")

    row = (f"| `{board}` | {num(p['p0'], 1)} | {num(p['n'], 2)} | {num(p['packet_sd'], 2)} | {num(p['shadow_sd'], 2)} | "
           f"{num(p['adv_rate'], 1)} | {num(p['r50'], 1)} | {num(p['w'], 2)} |")
    assert quoted(row), row


def test_the_ble_regression_and_spreads_docs_sensors_states_are_measured(ble):
    coverages = {board: fit.ble_coverage(board, ble, sims=100) for board in sorted(PRESETS)}
    for part in fit.ble_text(ble, coverages).split("|"):
        assert quoted(part), f"docs/sensors.md should say: {part}"


def test_the_light_noise_docs_sensors_states_is_measured():
    text = flight_stats.tails_text(*flight_stats.light_tails(ROOT))
    assert quoted(text), f"docs/sensors.md should say: {text}"
    assert quoted(flight_stats.resid_ratio_text(ROOT)), flight_stats.resid_ratio_text(ROOT)
