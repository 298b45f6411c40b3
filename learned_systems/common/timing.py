"""Wall-time measurement shared by the benchmarks."""

from __future__ import annotations

import time

import numpy as np


def calls_per_second(call, repeats: int) -> float:
    """1 / the median wall time of `repeats` calls of `call()`, after one to warm up."""
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1.0 / float(np.median(times))
