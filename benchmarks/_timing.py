"""Shared timing helper of the benchmark scripts."""

import time


def best_of(fn, *args, repeat=5):
    """Best wall-clock time of ``repeat`` calls ``fn(*args)``, in seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return min(times)
