"""10^5 calls in a loop leave the process's memory where it was."""
import gc
import os

import numpy as np
import pytest

import rangepose
from conftest import make_instance

CALLS = 100_000


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"),
                    reason="needs /proc")
def test_hundred_thousand_calls_do_not_grow_memory():
    _, u, v, z, s = make_instance(7, n=5)
    bad = z.copy()
    bad[1] = np.nan

    def one(i):
        if i % 10 == 9:  # the error path too
            try:
                rangepose.estimate(bad, s, u=u, v=v)
            except ValueError:
                pass
            return
        r = rangepose.estimate(z, s, u=u, v=v)
        # Touch every output so its conversion runs.
        _ = (r.pose, r.covariance, r.minima[0].covariance, r.outliers,
             [st.candidates for st in r.stages], r.message)

    for i in range(5000):
        one(i)
    gc.collect()
    before = rss_bytes()
    for i in range(CALLS):
        one(i)
    gc.collect()
    after = rss_bytes()
    growth = after - before
    print(f"[ memory ] {CALLS} calls: RSS {before / 2**20:.1f} MiB -> "
          f"{after / 2**20:.1f} MiB ({growth / 1024:+.0f} KiB, "
          f"{growth / CALLS:.2f} bytes per call)")
    assert growth < 2 * 2**20
