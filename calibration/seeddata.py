"""Parsers for the seed-data files (formats in ../shared/seed-data/README.md)."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def seed_dir() -> Path | None:
    """Where the seed data is: $BT_SEEK_SEED_DATA, or ../shared/seed-data beside the checkout."""
    env = os.environ.get("BT_SEEK_SEED_DATA")
    candidates = [Path(env)] if env else []
    candidates.append(ROOT.parent / "shared" / "seed-data")
    for c in candidates:
        if (c / "README.md").exists():
            return c
    return None


@dataclass
class BleRecord:
    board: str
    distance: float
    repeat: int
    t: np.ndarray  # s since the first packet
    rssi: np.ndarray  # dBm per packet

    @property
    def rate(self) -> float:
        """Packets per second over the file."""
        span = self.t[-1] - self.t[0]
        return (len(self.t) - 1) / span if span > 0 else float("nan")


_BLE_NAME = re.compile(r"(dev_board|small_board)_(\d+)m-(\d+)\.txt$")
_BLE_LINE = re.compile(r"^(\d\d):(\d\d):(\d\d)\.(\d{3}) -> (-?\d+),")


def ble_records(root: Path) -> list[BleRecord]:
    out = []
    for path in sorted((root / "rssi").glob("*.txt")):
        m = _BLE_NAME.search(path.name)
        if not m:
            continue
        ts, rs = [], []
        for line in path.read_text(errors="replace").splitlines():
            lm = _BLE_LINE.match(line)
            if lm:
                h, mi, s, ms, r = map(int, lm.groups())
                ts.append(h * 3600 + mi * 60 + s + ms / 1000)
                rs.append(r)
        if len(ts) < 2:
            continue
        t = np.array(ts)
        t = np.where(t < t[0], t + 86400, t) - t[0]  # past midnight
        out.append(BleRecord(m.group(1), float(m.group(2)), int(m.group(3)), t, np.array(rs, dtype=float)))
    return out


def manual_temperatures(root: Path) -> dict[int, dict[float, np.ndarray]]:
    """trial -> distance (m) -> temperatures (deg C) at about 5 Hz."""
    out: dict[int, dict[float, np.ndarray]] = {}
    for path in sorted((root / "temp" / "manual").glob("trial*/temp_*m.csv")):
        trial = int(path.parent.name.removeprefix("trial"))
        d = float(path.name.removeprefix("temp_").removesuffix("m.csv"))
        vals = [float(x.split("=")[1]) for x in path.read_text().split() if x.startswith("temp=")]
        out.setdefault(trial, {})[d] = np.array(vals)
    return out


def _csv(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", ndmin=2)


@dataclass
class Flight:
    kind: str  # "light" or "heat"
    name: str
    pos: np.ndarray  # t_s, x, y, z
    ranges: np.ndarray  # t_s, left, front, right, back (m)
    signal: np.ndarray  # t_s, value
    action: np.ndarray  # t_s, action (1 run, 2 tumble, 3 avoid)


def flights(root: Path) -> list[Flight]:
    out = []
    dirs = [("light", p) for p in sorted((root / "light").glob("trial*"))]
    dirs += [("heat", p) for p in sorted((root / "temp").glob("*/trial*")) if p.parent.name != "manual"]
    for kind, d in dirs:
        sig = d / ("intensity.csv" if kind == "light" else "temp.csv")
        if not (d / "pos.csv").exists() or not sig.exists():
            continue
        pos = _csv(d / "pos.csv")
        pos[:, 0] /= 1000
        rng = _csv(d / "range.csv")
        rng[:, 0] /= 1000
        rng[:, 1:] /= 1000
        s = _csv(sig)
        s[:, 0] /= 1000
        act = _csv(d / "action.csv") if (d / "action.csv").exists() else np.zeros((0, 2))
        act[:, 0] /= 1000
        name = f"{kind}/{d.parent.name + '/' if kind == 'heat' else ''}{d.name}"
        out.append(Flight(kind, name, pos, rng, s, act))
    return out
