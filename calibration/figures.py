"""Draw the model-against-data figures of docs/sensors.md.

    python3 -m pip install -e '.[figures]'
    python3 -m calibration.figures            # writes docs/img/sensor_*.png
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bt_seek_sensors.ble import PRESETS  # noqa: E402
from bt_seek_sensors.heat import HANDHELD  # noqa: E402
from bt_seek_sim import ranger  # noqa: E402

from . import fit  # noqa: E402
from .seeddata import ROOT, ble_records, flights, manual_temperatures, seed_dir  # noqa: E402

OUT = ROOT / "docs" / "img"


def ble_figure(recs, path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex="col")
    rng = np.random.default_rng(1)
    for col, board in enumerate(sorted(PRESETS)):
        mine = [r for r in recs if r.board == board]
        ds = np.array(sorted({r.distance for r in mine}))
        grid = np.linspace(ds.min(), ds.max(), 25)
        sims = np.array([[fit.simulate_ble_file(PRESETS[board], d, 20.0, rng) for _ in range(150)] for d in grid])
        for row, (k, label) in enumerate(((0, "packet rate (packets/s)"), (1, "mean received RSSI (dBm)"))):
            ax = axes[row, col]
            lo, med, hi = np.nanpercentile(sims[:, :, k], [2.5, 50, 97.5], axis=1)
            ax.fill_between(grid, lo, hi, color="C0", alpha=0.25, label="model 95 % (20 s recordings)")
            ax.plot(grid, med, color="C0", label="model median")
            vals = [r.rate if k == 0 else r.rssi.mean() for r in mine]
            ax.plot([r.distance for r in mine], vals, "o", color="C3", ms=5, label="recordings")
            ax.set_ylabel(label)
            ax.set_title(f"{board}" if row == 0 else "")
            ax.grid(alpha=0.3)
        axes[1, col].set_xlabel("distance (m)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("BLE: model (path loss, shadowing, fading, logistic detection) against the open-field recordings")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def heat_figure(trial3, heat_flights, path: Path) -> None:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    pred = fit.heat_manual_replay(trial3, **HANDHELD)
    for i, (d, rec) in enumerate(sorted(trial3.items())):
        t = np.arange(len(rec)) / 5.0
        a.plot(t, rec, ".", ms=2, color=f"C{i % 10}")
        a.plot(t, pred[d], "-", color=f"C{i % 10}", lw=1, label=f"{d:g} m")
    a.set_xlabel("time held (s)")
    a.set_ylabel("temperature (deg C)")
    a.set_title("hand-held, trial 3: records (dots), model (lines)")
    a.legend(fontsize=7, ncol=3)
    a.grid(alpha=0.3)
    seen = [fit.flight_step_noise(f) for f in heat_flights]
    b.bar(range(len(seen)), seen, color="C3", label="flights")
    b.axhline(fit.heat_step_noise(), color="C0", label="model (1 m from the fire)")
    b.set_xticks(range(len(seen)), [f.name.removeprefix("heat/") for f in heat_flights], rotation=30, fontsize=7)
    b.set_ylabel("reading-to-reading spread (deg C, robust)")
    b.set_title("noise at 5 Hz")
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def light_figure(light_flights, path: Path) -> None:
    fig, axes = plt.subplots(1, len(light_flights), figsize=(11, 4))
    for ax, f in zip(np.atleast_1d(axes), light_flights):
        t, _, _, lux = fit.airborne(f)
        th, rmse, pred = fit.light_path_fit(f)
        ax.semilogy(t - t[0], np.maximum(lux, 0.5), ".", ms=3, color="C3", label="recorded")
        ax.semilogy(t - t[0], pred, "-", color="C0", label=f"model along the path (rms log error {rmse:.2f})")
        ax.set_xlabel("flight time (s)")
        ax.set_ylabel("intensity (lux)")
        ax.set_title(f"{f.name}: fitted source ({th[0]:.2f}, {th[1]:.2f}) m")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def ranger_figure(all_flights, path: Path) -> None:
    table = fit.range_noise_table(all_flights)
    fig, ax = plt.subplots(figsize=(6, 4))
    c = [x[0] for x in table]
    ax.plot(c, [x[1] for x in table], "o", color="C3", label="flight logs (robust)")
    d = np.linspace(0.05, 4.0, 100)
    ax.plot(d, [ranger.noise_sd(x) for x in d], color="C0", label="model")
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("reading noise (m)")
    far, invalid = fit.range_odd_fractions(all_flights)
    ax.set_title(f"VL53L1X refreshes: spurious 4-5.5 m {far:.1%}, invalid {invalid:.1%}")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    root = seed_dir()
    if root is None:
        raise SystemExit("no seed data found (set BT_SEEK_SEED_DATA)")
    warnings.filterwarnings("ignore", message="loadtxt")
    OUT.mkdir(parents=True, exist_ok=True)
    fl = flights(root)
    ble_figure(ble_records(root), OUT / "sensor_ble.png")
    heat_figure(manual_temperatures(root)[3], [f for f in fl if f.kind == "heat"], OUT / "sensor_heat.png")
    light_figure([f for f in fl if f.kind == "light"], OUT / "sensor_light.png")
    ranger_figure(fl, OUT / "sensor_ranger.png")
    print(f"wrote {OUT}/sensor_{{ble,heat,light,ranger}}.png")


if __name__ == "__main__":
    main()
