"""Benchmark: a bounded load test of ``physval serve`` on loopback.

Builds a small store (the bundled PET campaign and a synthetic one, kirchhoff-rod at two
resolutions, graded), starts ``physval serve`` (uvicorn) as a subprocess, then sends 2000
requests, 16 at a time, spread over the page, both API routes and the figures. Every response
must be 200 (the run fails otherwise). Prints p50/p99 latency per route and, as the ratio this
machine's speed cancels out of, each route's p50 over the static page's p50 measured in the same
run. Run on demand: ``python benchmarks/bench_serve_load.py [--store DIR_OR_URL]`` (with
``--store``, that store is served instead of a fresh one).
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).parents[1]
REQUESTS, CONCURRENCY = 2000, 16


def build_store(path: Path) -> None:
    """Two campaigns × two kirchhoff-rod variants, graded."""
    from physval_data.ingest import ingest_campaign
    from physval_data.scoring import score_protocol
    from physval_data.simulate import simulate_campaigns
    from physval_data.store import Store

    store = Store(path)
    for folder in (REPO / "tests/data/pet_clamp_a",
                   REPO / "experiments/cantilever/synthetic-pet-acetate-vps"):
        ingest_campaign(folder, store)
    for n in (10, 20):
        simulate_campaigns(store, "cantilever", "kirchhoff-rod", {"n_elements": n})
    score_protocol(store, "cantilever")


async def load(base: str, paths: list[str]) -> dict[str, list[float]]:
    """Send every path (in order, CONCURRENCY at a time); latencies [s] per route."""
    queue: asyncio.Queue[str] = asyncio.Queue()
    for path in paths:
        queue.put_nowait(path)
    latencies: dict[str, list[float]] = {}
    failures: list[str] = []

    async def worker(client: httpx.AsyncClient) -> None:
        while not queue.empty():
            path = queue.get_nowait()
            start = time.perf_counter()
            try:
                response = await client.get(path)
            except httpx.HTTPError as exc:
                failures.append(f"{path}: {type(exc).__name__}: {exc}")
                continue
            elapsed = time.perf_counter() - start
            if response.status_code != 200:
                failures.append(f"{path}: HTTP {response.status_code}")
            route = "/figure" if path.startswith("/figure/") else path
            latencies.setdefault(route, []).append(elapsed)

    limits = httpx.Limits(max_connections=CONCURRENCY)
    async with httpx.AsyncClient(base_url=base, limits=limits, timeout=60) as client:
        await asyncio.gather(*(worker(client) for _ in range(CONCURRENCY)))
    if failures:
        raise SystemExit(f"{len(failures)} failed request(s), first: {failures[0]}")
    return latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        store = args.store or str(Path(tmp) / "store")
        if args.store is None:
            build_store(Path(store))
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        server = subprocess.Popen([sys.executable, "-m", "physval_data.cli", "--store", store,
                                   "serve", "--port", str(port)], stdout=subprocess.DEVNULL)
        base = f"http://127.0.0.1:{port}"
        try:
            for _ in range(600):
                try:
                    grades = httpx.get(base + "/api/grades", timeout=5).json()
                    break
                except httpx.HTTPError:
                    time.sleep(0.2)
            else:
                raise SystemExit("physval serve did not answer")
            routes = ["/", "/api/grades", "/api/campaigns"] + [g["figure"] for g in grades]
            paths = [routes[k % len(routes)] for k in range(REQUESTS)]
            start = time.perf_counter()
            latencies = asyncio.run(load(base, paths))
            wall = time.perf_counter() - start
        finally:
            server.terminate()
            server.wait(timeout=30)
    page_p50 = float(np.percentile(latencies["/"], 50))
    print(f"{REQUESTS} requests, {CONCURRENCY} at a time, no error, {wall:.1f} s"
          f" ({REQUESTS / wall:.0f} requests/s); {len(grades)} grades")
    print(f"{'route':<16} {'n':>5} {'p50 [ms]':>9} {'p99 [ms]':>9} {'p50 / page p50':>15}")
    for route, values in sorted(latencies.items()):
        p50, p99 = np.percentile(values, [50, 99])
        print(f"{route:<16} {len(values):>5} {1e3 * p50:>9.1f} {1e3 * p99:>9.1f}"
              f" {p50 / page_p50:>15.2f}")
    every = np.concatenate([np.asarray(v) for v in latencies.values()])
    p50, p99 = np.percentile(every, [50, 99])
    print(f"{'all':<16} {len(every):>5} {1e3 * p50:>9.1f} {1e3 * p99:>9.1f}")


if __name__ == "__main__":
    main()
