"""The GIL is released while estimating: calls from several threads run in
parallel and give the serial answers."""
import hashlib
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import rangepose
from conftest import make_odometry_instance

NUM_TASKS = 8


def tasks():
    return [make_odometry_instance(300 + k, n=150)[1]
            for k in range(NUM_TASKS)]


def solve(task):
    return rangepose.estimate(**task)


def best_times(fn, work, repeats=3):
    """Best wall times of running fn over work serially and on 4 threads,
    and the results of the last runs."""
    serial_times, parallel_times = [], []
    serial = parallel = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        serial = [fn(t) for t in work]
        serial_times.append(time.perf_counter() - t0)
        with ThreadPoolExecutor(max_workers=4) as pool:
            t0 = time.perf_counter()
            parallel = list(pool.map(fn, work))
            parallel_times.append(time.perf_counter() - t0)
    return min(serial_times), min(parallel_times), serial, parallel


def machine_speedup():
    """The speedup this machine gives right now to 4 threads of work that
    releases the GIL (hashlib on 1 MiB blocks): below 2 on a 2-core machine
    when other processes load it."""
    block = b"x" * (1 << 20)

    def hash_work(_):
        for _ in range(25):
            hashlib.sha256(block).digest()

    serial, parallel, _, _ = best_times(hash_work, range(NUM_TASKS))
    return serial / parallel


def test_other_python_threads_run_during_a_call():
    task = tasks()[0]
    done = threading.Event()
    result = {}

    def work():
        result["r"] = rangepose.estimate(**task)
        done.set()

    worker = threading.Thread(target=work)
    count = 0
    worker.start()
    while not done.is_set():
        count += 1
    worker.join()
    assert result["r"].status in ("ok", "ambiguous")
    # With the GIL held for the whole call this loop could not run.
    assert count > 1000, count


def test_four_threads_give_the_serial_answers_faster():
    work = tasks()
    solve(work[0])  # warm up
    best_serial, best_parallel, serial, parallel = best_times(solve, work)
    for a, b in zip(serial, parallel):
        assert a.status == b.status
        assert a.status in ("ok", "ambiguous")
        # Equal to 1e-12: Eigen's vectorised sums depend on where the heap
        # puts each block, which differs between threads in the last bits.
        assert np.allclose(a.pose, b.pose, rtol=1e-12, atol=1e-12)
        assert np.allclose(a.covariance, b.covariance, rtol=1e-12, atol=0)
        assert a.cost == pytest.approx(b.cost, rel=1e-12)
        assert len(a.minima) == len(b.minima)
    reference = machine_speedup()
    speedup = best_serial / best_parallel
    print(f"[ threads ] {NUM_TASKS} calls: serial {best_serial:.3f} s, "
          f"4 threads {best_parallel:.3f} s, speedup {speedup:.2f}x on "
          f"{os.cpu_count()} cores (hashlib on the same threads: "
          f"{reference:.2f}x)")
    if reference < 1.3:
        pytest.skip(f"this machine gives 4 threads only {reference:.2f}x "
                    "right now (busy, or one core): no speedup to check")
    assert best_parallel < 0.85 * best_serial
    assert speedup > 0.7 * reference
