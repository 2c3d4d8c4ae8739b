#!/usr/bin/env python3
"""The Python binding's overhead over C++ on the same problems, in one run.

Writes a pool of N = 5 problems like BM_EstimateNoOdometry/5's (the seed
paper's simulation: sigma 0.05 m, robot-to-robot distances 1-2 m,
displacements 3-6 m between measurements), runs rangepose_bench on them
(BM_EstimateProblemFile, next to BM_EstimateNoOdometry/5) and times
rangepose.estimate on the same problems, alternating C++ and Python rounds;
prints the medians and the overhead (target: at most 15%).

    PYTHONPATH=build/python python3 bench/python_overhead.py \
        --bench=build/bin/rangepose_bench
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import rangepose


def paper_instance(rng, n=5, sigma=0.05):
    """Robot 2 1-2 m from robot 1 at every measurement; each robot moves
    3-6 m between measurements in a random direction."""
    truth = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
    c, s = np.cos(truth[2]), np.sin(truth[2])
    rot = np.array([[c, -s], [s, c]])
    u = np.zeros((n, 2))
    g = np.zeros((n, 2))  # robot 2 in frame {1}
    for i in range(n):
        if i > 0:
            a = rng.uniform(-np.pi, np.pi)
            u[i] = u[i - 1] + rng.uniform(3, 6) * np.array([np.cos(a),
                                                             np.sin(a)])
        a = rng.uniform(-np.pi, np.pi)
        g[i] = u[i] + rng.uniform(1, 2) * np.array([np.cos(a), np.sin(a)])
    truth[:2] = g[0] - rot @ np.array([0.0, 0.0])
    v = (g - truth[:2]) @ rot  # C^T (g - p)
    z = np.abs(np.linalg.norm(g - u, axis=1) + sigma * rng.standard_normal(n))
    return u, v, z, np.full(n, sigma)


def bench_medians(bench, path, repetitions, min_time):
    env = dict(os.environ, RANGEPOSE_BENCH_PROBLEMS=path)
    out = subprocess.run(
        [bench, "--benchmark_filter=^BM_EstimateNoOdometry/5$|"
                "^BM_EstimateProblemFile$",
         f"--benchmark_repetitions={repetitions}",
         f"--benchmark_min_time={min_time}",
         "--benchmark_format=json"], env=env, capture_output=True,
        text=True, check=True).stdout
    times = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        scale = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9, "s": 1.0}[b["time_unit"]]
        times.setdefault(b["run_name"], []).append(b["real_time"] * scale)
    return times


def python_round(pool, calls):
    t0 = time.perf_counter()
    for k in range(calls):
        u, v, z, s = pool[k % len(pool)]
        rangepose.estimate(z, s, u=u, v=v)
    return (time.perf_counter() - t0) / calls


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bench", default="build/bin/rangepose_bench")
    p.add_argument("--pool", type=int, default=64)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--calls", type=int, default=2000,
                   help="Python calls per round")
    p.add_argument("--min_time", type=float, default=0.5,
                   help="seconds per C++ repetition")
    args = p.parse_args(argv)
    rng = np.random.default_rng(5)
    pool = [paper_instance(rng) for _ in range(args.pool)]
    with tempfile.NamedTemporaryFile("w", suffix=".jsonl",
                                     delete=False) as f:
        for u, v, z, s in pool:
            f.write(json.dumps({"measurements": [
                {"u": u[i].tolist(), "v": v[i].tolist(),
                 "range": float(z[i]), "sigma": float(s[i])}
                for i in range(len(z))]}) + "\n")
        path = f.name
    try:
        cpp, cpp_file, py = [], [], []
        for _ in range(args.rounds):
            t = bench_medians(args.bench, path, 1, args.min_time)
            cpp += t.get("BM_EstimateNoOdometry/5", [])
            cpp_file += t["BM_EstimateProblemFile"]
            py.append(python_round(pool, args.calls))
    finally:
        os.unlink(path)
    med = statistics.median
    us = 1e6
    print(f"BM_EstimateNoOdometry/5 (its own pool)     median "
          f"{med(cpp) * us:8.1f} us")
    print(f"BM_EstimateProblemFile  (the Python pool)  median "
          f"{med(cpp_file) * us:8.1f} us")
    print(f"rangepose.estimate      (the Python pool)  median "
          f"{med(py) * us:8.1f} us")
    print(f"overhead of the Python call: "
          f"{(med(py) / med(cpp_file) - 1) * 100:+.1f}% "
          f"(over BM_EstimateNoOdometry/5: "
          f"{(med(py) / med(cpp) - 1) * 100:+.1f}%), {args.rounds} rounds")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
