"""What serving a run to Groot2 costs when no client asks for it: whole processes, interleaved.

    python bench/bench_groot2.py                 # 5 pairs
    python bench/bench_groot2.py --repeats 9 --write

Each pair runs ``bt-seek run trees/heat.yaml --no-record -q`` once with ``--groot2 PORT`` and once
without, pinned to one core, and reads each child's CPU time. A server nobody connects to costs one
flag test per tick; this measures whether that shows above the run-to-run noise.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bench_run import checkout_env  # noqa: E402
from figures import commit_of, save  # noqa: E402


def free_tcp_pair() -> int:
    """A port p with p and p + 1 free on 127.0.0.1 (the Groot2 server takes both)."""
    for _ in range(100):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port < 65534:
            try:
                with socket.socket() as t:
                    t.bind(("127.0.0.1", port + 1))
                return port
            except OSError:
                continue
    raise SystemExit("no two free ports in a row")


def cpu_of(args: list[str], cpu: int | None) -> float:
    """CPU seconds of one child process."""
    pre = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    proc = subprocess.Popen(args, env=checkout_env(ROOT), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, preexec_fn=pre)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(args)} failed")
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    """Measure the pairs; print the medians; --write saves docs/figures/groot2_cost.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=min(os.cpu_count() or 1, 2) - 1)
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args()
    commit = commit_of(ROOT)
    cpu = None if a.cpu < 0 else a.cpu
    base = [sys.executable, "-m", "bt_seek.cli", "run", "trees/heat.yaml", "--no-record", "-q"]
    cpu_of(base, cpu)  # the first run writes the bytecode cache; not measured
    served, plain = [], []
    for _ in range(a.repeats):
        served.append(cpu_of(base + ["--groot2", str(free_tcp_pair())], cpu))
        plain.append(cpu_of(base, cpu))
        time.sleep(0.1)
    print(f"CPU s, median of {a.repeats} (best): with --groot2 {statistics.median(served):.2f} ({min(served):.2f}), "
          f"without {statistics.median(plain):.2f} ({min(plain):.2f})")
    if a.write:
        save("groot2_cost", {"repeats": a.repeats, "served": served, "plain": plain}, commit=commit)


if __name__ == "__main__":
    main()
