"""DTW for path clustering: dtaidistance's C ``dtw_ndim`` against the numpy anti-diagonal DP.

Both compute the one definition the clustering uses (sqrt of the least summed squared point
distance over warpings); the script checks they agree, then prints the median time per pair on
~50-point 2-D paths. Run: ``.venv/bin/python benchmarks/bench_dtw.py [repeats]``.

Figures on the project's 2-core machine (Python 3.11, numpy 2.4.6, dtaidistance 2.5.1), median
per pair over 5 rounds of 200 pairs, 2026-12-13:
    dtaidistance C dtw_ndim.distance_fast            21 us
    dtaidistance C dtw_ndim.distance(use_c=True)     32 us
    numpy anti-diagonal DP                           680 us
    dtaidistance dtw_ndim.distance (default, Python) 12 ms
so the clustering uses the C library (``distance_fast``) and keeps the numpy DP as the fallback
when the C extension does not load. Note dtaidistance's ``use_c`` defaults to False.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dtaidistance import dtw_ndim  # noqa: E402

from segman_ros.core.phase2.search.clustering import dtw_c, dtw_numpy  # noqa: E402


def pairs(count: int, n: int = 50, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random-walk paths of ``n`` points and noisy copies (what Bi-RRT repeats look like)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        a = np.cumsum(rng.normal(scale=0.05, size=(n, 2)), axis=0)
        b = a + rng.normal(scale=0.02, size=(n, 2))
        out.append((a, b))
    return out


def per_pair_us(fn, data, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        for a, b in data:
            fn(a, b)
        times.append((time.perf_counter() - t) / len(data) * 1e6)
    return statistics.median(times)


def main(count: int = 200, rounds: int = 5) -> None:
    data = pairs(count)
    for a, b in data[:20]:
        ref = dtw_numpy(a, b)
        assert abs(dtw_c(a, b) - ref) < 1e-9 * max(1.0, ref)
        assert abs(dtw_ndim.distance(a, b, use_c=True) - ref) < 1e-9 * max(1.0, ref)
    print(f"DTW per pair, {len(data[0][0])}-point 2-D paths, median of {rounds} x {count} pairs")
    rows = [
        ("dtaidistance C dtw_ndim.distance_fast", dtw_c, data),
        ("dtaidistance C dtw_ndim.distance(use_c=True)",
         lambda a, b: dtw_ndim.distance(a, b, use_c=True), data),
        ("numpy anti-diagonal DP", dtw_numpy, data),
        ("dtaidistance dtw_ndim.distance (pure Python)", dtw_ndim.distance, data[: max(1, count // 10)]),
    ]
    for name, fn, d in rows:
        print(f"  {name:48s} {per_pair_us(fn, d, rounds):9.1f} us")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
