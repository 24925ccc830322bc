"""The CRTP peer as a network service under a flood: memory, and a flight afterwards.

Starts ``bt-seek cfsim trees/heat.yaml`` on a free loopback port, sends it N random datagrams
(default 1 000 000; any bytes, any length up to 64) from one socket, then flies the heat tree
through it with ``bt-seek run --world crazyflie`` while a second socket sends random datagrams
at 1 kHz. Prints the peer's resident memory before, during and after, what it counted, and
how the flight ended.

    python bench/peer_flood.py                 # 1e6 datagrams, then the flight under a 1 kHz stream
    python bench/peer_flood.py --datagrams 100000
"""

from __future__ import annotations

import argparse
import json
import random
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("bt-seek"))


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datagrams", type=int, default=1_000_000)
    ap.add_argument("--rate", type=float, default=1000.0, help="garbage datagrams per second during the flight")
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix="peer-flood-"))
    peer = subprocess.Popen([EXE, "cfsim", str(ROOT / "trees/heat.yaml"), "--port", "0", "--seed", "3",
                             "--out", str(out / "peer")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = peer.stdout.readline()
    port = int(re.search(r"udp://127\.0\.0\.1:(\d+)", line).group(1))
    time.sleep(0.5)
    rss0 = rss_kb(peer.pid)
    rng = random.Random(1)
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.perf_counter()
    peaks = []
    for i in range(args.datagrams):
        a.sendto(rng.randbytes(rng.randint(0, 64)), ("127.0.0.1", port))
        if i % 2000 == 1999:
            time.sleep(0.002)  # the kernel drops what the peer's socket buffer cannot hold; keep most of it
        if i % 100_000 == 99_999:
            peaks.append(rss_kb(peer.pid))
    flood_s = time.perf_counter() - t0
    a.close()
    rss1 = rss_kb(peer.pid)
    print(f"flood: {args.datagrams} random datagrams in {flood_s:.1f} s; peer RSS {rss0} kB before, "
          f"{rss1} kB after (every 100k: {', '.join(map(str, peaks))} kB)")
    time.sleep(2.5)  # the flooding socket has gone quiet: the peer takes the next client

    stop = threading.Event()
    sent = [0]

    def garbage() -> None:
        b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        period = 1.0 / args.rate
        nxt = time.perf_counter()
        while not stop.is_set():
            b.sendto(rng.randbytes(rng.randint(1, 32)), ("127.0.0.1", port))
            sent[0] += 1
            nxt += period
            time.sleep(max(0.0, nxt - time.perf_counter()))
        b.close()

    run = subprocess.Popen([EXE, "run", str(ROOT / "trees/heat.yaml"), "--world", "crazyflie", "--uri",
                            f"udp://127.0.0.1:{port}", "--out", str(out / "run"), "--no-rrd", "-q"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # the run has connected and taken the peer
    g = threading.Thread(target=garbage, daemon=True)
    g.start()
    samples = []
    while run.poll() is None:
        samples.append(rss_kb(peer.pid))
        time.sleep(1.0)
    stop.set()
    g.join(2)
    stdout, stderr = run.communicate()
    peer.terminate()
    peer.communicate(timeout=30)
    report = json.loads((out / "peer" / "peer.json").read_text())
    print(f"flight under a {args.rate:.0f} Hz stream ({sent[0]} datagrams from a second socket): exit {run.returncode}: "
          f"{stdout.strip() or stderr.strip()}")
    print(f"peer RSS during the flight: min {min(samples)} kB, max {max(samples)} kB")
    print(f"peer counted: {report['packets_in']} packets from its client, {report['refused_packets']} refused from "
          f"others, {sum(report['bad_packets'].values())} malformed in {len(report['bad_packets'])} kinds, "
          f"{report['take_offs']} take-off(s), crashed {report['crashed']}, landed {report['landed']}, "
          f"{report['events_total']} events ({len(report['events'])} kept)")


if __name__ == "__main__":
    main()
