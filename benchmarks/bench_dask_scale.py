"""fit_dask on a local Dask cluster against fit_batches, projected to 1 h of logs.

In one run, on the 4-joint PUMA 560 with the paper structure (noise-free
samples written to ``.npy`` chunk files first, generation timed apart):
``fit_batches`` in one process over the memory-mapped files (default BLAS
threads), ``fit_dask`` on a ``LocalCluster`` of 1 and 2 single-threaded worker
processes from lazily loaded Dask arrays (and of 2 on a quarter of the
samples): time, samples/s, peak RSS (per worker), BLAS threads in a worker,
agreement of ``coef_``. Then the single-threaded cost of one chunk's partial
normal equations and of one ``p x p`` merge, 4-joint paper and 6-joint
Lagrangian models, projected to 3.6 million samples (1 h at 1 kHz) on 1-32
workers. Goals: 2 workers >= 1.6x the throughput of 1; 2 workers no slower
than 1.2x fit_batches; peak RSS per worker within 20 % at a quarter of the data.

Run: ``python benchmarks/bench_dask_scale.py`` (options ``--samples 1000000
--chunk 50000 --out benchmarks/results/dask_scale.txt --repeat 1 --skip-6dof``).
"""

import argparse
import math
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil
from threadpoolctl import threadpool_info, threadpool_limits

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.distributed import (
    begin_fit,
    chunk_samples,
    fit_dask,
    sample_statistics,
)

LOG_SAMPLES = 3_600_000  # one hour at 1 kHz
PAPER = dict(structure="paper")
CLUSTER = dict(threads_per_worker=1, processes=True, dashboard_address=None)
LINES = []


def say(line=""):
    print(line, flush=True)
    LINES.append(line)


def uptime():
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def peak_mib(reset=False):
    """Peak RSS (VmHWM) in MiB since the start or the last reset (not ru_maxrss,
    which a spawned worker inherits from its forked parent)."""
    if reset:
        Path("/proc/self/clear_refs").write_text("5")  # VmHWM := current RSS
    status = Path("/proc/self/status").read_text().splitlines()
    return next(int(ln.split()[1]) for ln in status if ln.startswith("VmHWM")) / 1024


def blas_threads():
    """BLAS/OpenMP pools loaded in this process, and the thread variables."""
    import sklearn_kbm.distributed  # noqa: F401  (loads scipy's BLAS as a fit does)

    pools = sorted(
        {f"{i['internal_api']}={i['num_threads']}" for i in threadpool_info()}
    )
    env = [
        f"{k}={os.environ.get(k)}" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
    ]
    return " ".join(pools + env)


def generate(folder, n, chunk):
    robot = load_robot("puma560", n_joints=4)
    files = []
    for i, a in enumerate(range(0, n, chunk)):
        X, y = make_inverse_dynamics(robot, min(chunk, n - a), random_state=i)
        fx, fy = folder / f"X_{i:04d}.npy", folder / f"y_{i:04d}.npy"
        np.save(fx, X)
        np.save(fy, y)
        files.append((fx, fy))
    return files


def lazy(paths):
    """One Dask array from .npy files, each read (memory-mapped) by a task."""
    import dask
    import dask.array as da

    parts = []
    for f in paths:
        head = np.load(f, mmap_mode="r")  # shape and dtype only
        task = dask.delayed(np.load)(str(f), mmap_mode="r")
        parts.append(da.from_delayed(task, head.shape, head.dtype))
    return da.concatenate(parts)


def timed(fn, repeat):
    times = []
    for _ in range(repeat):
        times.append(time.perf_counter())
        out = fn()
        times[-1] = time.perf_counter() - times[-1]
    return min(times), out


def on_cluster(files, workers, repeat):
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, **CLUSTER) as cluster, Client(cluster) as c:
        blas = c.run(blas_threads)  # also imports sklearn_kbm there
        start = time.perf_counter() - t0
        base = c.run(peak_mib, True)
        X, y = lazy([f for f, _ in files]), lazy([g for _, g in files])
        own = peak_mib(reset=True)  # the client (and the nannies) live in this process
        t, model = timed(lambda: fit_dask(KBMInverseDynamics(**PAPER), X, y), repeat)
        own = peak_mib() - own
        peak = c.run(peak_mib)
    return dict(t=t, model=model, start=start, blas=blas, base=base, peak=peak, own=own)


def chunk_cost(model, plan, X, y):
    """Single-threaded seconds: one chunk's statistics, one merge of two as
    fit_dask does (in place into the first operand; here ``s`` with itself,
    the same cost) and one plain add in place."""
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        s = sample_statistics(plan, X, y)
        t1 = time.perf_counter()
        out = s.merge(s)  # as a node of fit_dask's tree
        t2 = time.perf_counter()
        out.normal.A += s.normal.A
        return t1 - t0, t2 - t1, time.perf_counter() - t2


def prepared(structure, X, y):
    model = KBMInverseDynamics(structure=structure)
    _, _, plan = begin_fit(model, X, y, solver="normal")
    return model, plan


def hours(sec):
    return f"{sec / 3600:7.2f} h" if sec >= 3600 else f"{sec / 60:6.1f} min"


def project(name, X, y, structure):
    """Accumulation / N + the tree: log2(N) adds of two p x p matrices (in place),
    and as fit_dask does it: a merge (fresh copy + add) per chunk and tree level."""
    model, plan = prepared(structure, X, y)
    t_chunk, t_merge, t_add = chunk_cost(model, plan, X, y)
    m, t = len(X), t_chunk / len(X)
    say(
        f"{name} (p = {model.n_params_}): chunk of {m} samples {t_chunk:.2f} s = "
        f"{t * 1e6:.1f} us/sample; p x p add {t_add:.3f} s, merge {t_merge:.3f} s"
    )
    n_chunks = math.ceil(LOG_SAMPLES / m)
    for n in (1, 2, 8, 32):
        ideal = LOG_SAMPLES * t / n + math.log2(n) * t_add
        per_chunk = LOG_SAMPLES * t / n + (n_chunks / n - 1 + math.log2(n)) * t_merge
        say(
            f"  N = {n:>2} workers: {hours(ideal)} (accumulation / N + log2(N) adds),"
            f" {hours(per_chunk)} (fit_dask: a merge per chunk)"
        )


def dask_section(files, n, repeat):
    mm = [(np.load(f, mmap_mode="r"), np.load(g, mmap_mode="r")) for f, g in files]
    rss = peak_mib(reset=True)
    t_ref, ref = timed(lambda: KBMInverseDynamics(**PAPER).fit_batches(mm), repeat)
    rss = peak_mib() - rss
    say(
        f"fit_batches, 1 process : {t_ref:8.2f} s {n / t_ref:8.0f} samples/s, "
        f"peak RSS growth {rss:.0f} MiB"
    )
    runs = {}
    q = max(1, round(len(files) / 4))
    for label, w, fs in (("1", 1, files), ("2", 2, files), ("2q", 2, files[:q])):
        r = runs[label] = on_cluster(fs, w, repeat)
        m = sum(np.load(g, mmap_mode="r").shape[0] for _, g in fs)
        r["rate"] = m / r["t"]
        say(
            f"fit_dask, {w} worker{'s' if w > 1 else ' '} : {r['t']:8.2f} s "
            f"{r['rate']:8.0f} samples/s, {m} samples; cluster start {r['start']:.1f}"
            f" s; client process peak growth {r['own']:.0f} MiB"
        )
        for addr in r["peak"]:
            say(
                f"    worker peak RSS {r['peak'][addr]:5.0f} MiB (at start "
                f"{r['base'][addr]:4.0f}); {r['blas'][addr]}"
            )
        if fs is files:
            d = np.abs(r["model"].coef_ - ref.coef_).max() / np.abs(ref.coef_).max()
            say(f"    max |coef - coef(fit_batches)| / max |coef| = {d:.1e}")
    speed = runs["2"]["rate"] / runs["1"]["rate"]
    ratio = runs["2"]["t"] / t_ref
    pk, pq = max(runs["2"]["peak"].values()), max(runs["2q"]["peak"].values())
    apart = abs(pk - pq) / pq
    say("")
    for ok, text in (
        (speed >= 1.6, f"2 workers / 1 worker throughput {speed:.2f}x (goal >= 1.6)"),
        (ratio <= 1.2, f"2-worker fit_dask / fit_batches time {ratio:.2f} (<= 1.2)"),
        (
            apart <= 0.2,
            f"worker peak RSS, all vs a quarter of the samples: {pk:.0f}"
            f" vs {pq:.0f} MiB, {100 * apart:.0f} % apart (goal <= 20 %)",
        ),
    ):
        say(f"{'PASS' if ok else 'MISS'}  {text}")


def six_dof():
    X, y = make_inverse_dynamics(load_robot("puma560", n_joints=6), 500, random_state=0)
    model, _ = prepared("lagrangian", X, y)
    p = model.n_params_  # 23,189
    m = chunk_samples(6, p)  # one design block of sample_statistics (6 rows each)
    gram = 8 * p * p
    need = 2 * gram + 3 * 8 * 6 * m * p  # A, its merge copy, design and its map
    avail = psutil.virtual_memory().available
    say(
        f"6 joints, Lagrangian: p x p = {gram / 2**30:.2f} GiB, chunk {m} samples "
        f"needs ~{need / 2**30:.1f} GiB, {avail / 2**30:.1f} GiB available"
    )
    if need > 0.8 * avail:
        return say("  not measured: too little memory on this machine")
    before = peak_mib(reset=True)
    project("6 joints, Lagrangian structure", X[:m], y[:m], "lagrangian")
    say(
        f"  peak RSS of that measurement {peak_mib() / 1024:.1f} GiB (before "
        f"{before / 1024:.1f}); fit_dask needs per worker about (split_every + 1) "
        f"x {gram / 2**30:.1f} GiB: {9 * gram / 2**30:.0f} GiB at split_every=8, "
        f"{3 * gram / 2**30:.0f} at 2; merges across machines move "
        f"{gram / 2**30:.1f} GiB each (not in the projection)"
    )


def main(args):
    n, c = args.samples, args.chunk
    say(f"# python benchmarks/bench_dask_scale.py --samples {n} --chunk {c}")
    say(f"uptime (start): {uptime()}")
    mem = psutil.virtual_memory()
    say(
        f"cores: {os.cpu_count()} (usable {len(os.sched_getaffinity(0))}); memory "
        f"{mem.total / 2**30:.1f} GiB, {mem.available / 2**30:.1f} GiB available"
    )
    say(f"main process: {blas_threads()}")
    if args.projection_only:
        say("fits skipped (--projection-only)")
    else:
        fits(args, n, c)
    say("")
    say(f"projection to one hour of logs ({LOG_SAMPLES} samples), one core a worker:")
    X, y = make_inverse_dynamics(load_robot("puma560", n_joints=4), c, random_state=0)
    project("4 joints, paper structure", X, y, "paper")
    if args.skip_6dof:
        say("6 joints, Lagrangian structure: skipped (--skip-6dof)")
    else:
        six_dof()
    say(f"uptime (end): {uptime()}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(LINES) + "\n")


def fits(args, n, c):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        files = generate(Path(tmp), n, c)
        say(
            f"data: 4-joint PUMA 560, {n} samples in {len(files)} chunk files, "
            f"generated in {time.perf_counter() - t0:.1f} s (not in the fit times)"
        )
        say("")
        dask_section(files, n, args.repeat)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--chunk", type=int, default=50_000)
    ap.add_argument("--out", default="benchmarks/results/dask_scale.txt")
    ap.add_argument("--repeat", type=int, default=1, help="best of this many fits")
    ap.add_argument("--skip-6dof", action="store_true")
    ap.add_argument(
        "--projection-only", action="store_true", help="skip the fits (sections 1-3)"
    )
    main(ap.parse_args())
