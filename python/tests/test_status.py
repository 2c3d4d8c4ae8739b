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


def test_per_range_outputs_against_direct_evaluation():
    _, u, v, z, s = make_instance(12, n=12)
    z = z.copy()
    z[5] += 3.0  # a gross outlier
    r = rangepose.estimate(z, s, u=u, v=v)
    assert r.status == "ok"
    assert list(r.outliers) == [5]
    assert list(np.flatnonzero(~r.inliers)) == [5]
    x, y, th = r.pose
    c, sn = np.cos(th), np.sin(th)
    predicted = np.linalg.norm(
        np.array([x, y]) + v @ np.array([[c, -sn], [sn, c]]).T - u, axis=1)
    assert np.allclose(r.whitened_residuals, (predicted - z) / s,
                       rtol=1e-9, atol=1e-9)
    assert abs(r.whitened_residuals[5]) > 30
    assert r.refined_poses is None
    assert r.loss == "huber"  # added because a range was rejected
    assert r.loss_scale == 2.0


def test_refined_poses_with_odometry():
    from conftest import make_odometry_instance
    _, kw = make_odometry_instance(3, n=40)
    r = rangepose.estimate(**kw)
    assert r.status in ("ok", "ambiguous"), r.message
    pose1, pose2 = r.refined_poses
    assert pose1.shape == pose2.shape == (40, 3)
    # The first pose defines each robot's frame.
    assert np.allclose(pose1[0], 0.0) and np.allclose(pose2[0], 0.0)
    # Residuals use the refined chains' positions.
    x, y, th = r.pose
    c, sn = np.cos(th), np.sin(th)
    predicted = np.linalg.norm(
        np.array([x, y]) + pose2[:, :2] @ np.array([[c, -sn], [sn, c]]).T -
        pose1[:, :2], axis=1)
    assert np.allclose(r.whitened_residuals,
                       (predicted - kw["ranges"]) / kw["sigmas"],
                       rtol=1e-9, atol=1e-9)
    assert r.inliers.all()
    assert r.loss is None
