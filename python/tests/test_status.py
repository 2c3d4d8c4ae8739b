"""Every status of the pipeline, as results (not exceptions)."""
import numpy as np
import pytest

import rangepose
from conftest import make_instance


def test_ok_has_covariance_and_one_minimum(instance):
    truth, u, v, z, s = instance
    r = rangepose.estimate(z, s, u=u, v=v)
    assert r.status == "ok"
    assert r.message == ""
    assert r.covariance.shape == (3, 3)
    assert np.allclose(r.covariance, r.covariance.T)
    assert np.all(np.linalg.eigvalsh(r.covariance) > 0)
    assert len(r.minima) == 1
    assert np.array_equal(r.minima[0].pose, r.pose)
    d = r.pose - truth
    d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
    assert d @ np.linalg.solve(r.covariance, d) < 16.27  # chi2_3(0.999)
    assert r.stages[-1].name == "refine"
    assert r.termination in ("CONVERGENCE", "USER_SUCCESS")
    assert r.iterations >= 1
    assert r.outliers.dtype == np.int64


def test_unobservable_when_robots_do_not_move():
    z = np.array([5.0, 5.01, 4.99, 5.0, 5.02])
    u = np.zeros((5, 2))
    v = np.ones((5, 2))
    r = rangepose.estimate(z, 0.05, u=u, v=v)
    assert r.status == "unobservable"
    assert r.message
    assert r.covariance is None


def test_ambiguous_lists_every_minimum():
    # Three ranges fix three unknowns with several exact solutions.
    found = 0
    for seed in range(40):
        truth, u, v, z, s = make_instance(200 + seed, n=3, sigma=0.01)
        r = rangepose.estimate(z, s, u=u, v=v)
        assert r.status in ("ok", "ambiguous", "unobservable"), r.message
        if r.status != "ambiguous":
            continue
        found += 1
        assert len(r.minima) >= 2
        costs = [m.cost for m in r.minima]
        assert costs == sorted(costs)
        assert all(m.covariance is not None for m in r.minima)
        assert r.message
    assert found > 0


def test_solver_failure_is_a_result():
    # Both robots on the x-axis: the linear method's system is degenerate.
    rng = np.random.default_rng(8)
    truth = np.array([1.2, 0.4, 0.7])
    c, s = np.cos(truth[2]), np.sin(truth[2])
    u = np.column_stack([rng.uniform(-10, 10, 6), np.zeros(6)])
    g = np.column_stack([rng.uniform(-10, 10, 6), np.zeros(6)])
    rot = np.array([[c, -s], [s, c]])
    v = (g - truth[:2]) @ rot  # C^T (g - p)
    z = np.maximum(np.linalg.norm(g - u, axis=1), 1e-3)
    r = rangepose.solve_linear(u, v, z, np.full(6, 0.05))
    assert r.status == "solver_failure"
    assert "degenerate" in r.message


def test_sdwls_result_fields(instance):
    _, u, v, z, s = instance
    r = rangepose.solve_sdwls(u, v, z, s)
    assert r.status == "ok"
    k = r.stationary_points.shape[0]
    assert r.stationary_points.shape == (k, 4)
    assert r.is_minimum.shape == (k,)
    assert r.is_minimum[0]
    assert np.all(np.diff(r.stationary_points[:, 3]) >= 0)
    assert r.stationary_points[0, 3] == r.cost
    assert r.num_complex_solutions == 28
    assert "SdWlsResult" in repr(r)
