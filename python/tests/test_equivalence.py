"""The bindings give the C++ pipeline's answers: compared with the
rangepose program (C++, the same library) on the same inputs."""
import json
import os

import numpy as np
import pytest

import rangepose
from conftest import (make_instance, odometry_arrays, problem_json, run_cli,
                      source_dir)

TOL = 1e-12


def close(a, b, tol=TOL):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    assert np.max(np.abs(a - b)) <= tol * scale if a.size else True


def pose_of(d):
    return [d["x"], d["y"], d["theta"]]


def check_same(result, out):
    assert result.status == out["status"]
    close(result.pose, pose_of(out["pose"]))
    assert result.cost == pytest.approx(out["cost"], rel=TOL, abs=TOL)
    if "covariance" in out:
        close(result.covariance, out["covariance"])
    else:
        assert result.covariance is None
    assert list(result.outliers) == out.get("outliers", [])
    assert len(result.minima) == len(out.get("minima", []))
    for m, o in zip(result.minima, out.get("minima", [])):
        close(m.pose, [o["x"], o["y"], o["theta"]])
        if "covariance" in o:
            close(m.covariance, o["covariance"])
        else:
            assert m.covariance is None
    assert [s.name for s in result.stages] == [s["name"]
                                               for s in out["stages"]]
    for s, o in zip(result.stages, out["stages"]):
        close(s.pose, pose_of(o["pose"]))
        if "candidates" in o and s.name.startswith("sdwls"):
            close(s.candidates[:, :3],
                  [[c["x"], c["y"], c["theta"]] for c in o["candidates"]])


@pytest.mark.parametrize("seed,n", [(1, 5), (2, 8), (3, 12), (4, 30)])
def test_estimate_equals_cli(seed, n, tmp_path):
    _, u, v, z, s = make_instance(seed, n=n)
    code, out = run_cli(problem_json(u, v, z, s), tmp_path)
    assert code in (0, 4)
    check_same(rangepose.estimate(z, s, u=u, v=v), out)


def test_estimate_with_outliers_equals_cli(tmp_path):
    _, u, v, z, s = make_instance(11, n=12)
    z = z.copy()
    z[3] += 2.0
    z[7] -= 1.5
    code, out = run_cli(problem_json(u, v, z, s), tmp_path)
    assert code == 0
    r = rangepose.estimate(z, s, u=u, v=v)
    check_same(r, out)
    assert list(r.outliers) == [3, 7]


def test_estimate_with_odometry_equals_cli(tmp_path):
    path = os.path.join(source_dir(), "examples", "data",
                        "two_robots_odometry.json")
    with open(path) as f:
        doc = json.load(f)
    code, out = run_cli(path, tmp_path)
    assert code == 0
    r = rangepose.estimate(**odometry_arrays(doc))
    check_same(r, out)
    assert "sdwls_relinearized" in [st.name for st in r.stages]


def test_estimate_with_range_covariance_equals_cli(tmp_path):
    path = os.path.join(source_dir(), "examples", "data",
                        "two_robots_correlated.json")
    with open(path) as f:
        doc = json.load(f)
    code, out = run_cli(path, tmp_path)
    assert code == 0
    ms = doc["measurements"]
    r = rangepose.estimate(
        [m["range"] for m in ms], u=[m["u"] for m in ms],
        v=[m["v"] for m in ms], range_covariance=doc["range_covariance"])
    check_same(r, out)


@pytest.mark.parametrize("flags,kwargs", [
    (["--loss=huber"], dict(loss="huber")),
    (["--loss=cauchy", "--loss_scale=1.5"], dict(loss="cauchy",
                                                 loss_scale=1.5)),
    (["--no_covariance"], dict(covariance=False)),
    (["--no_outlier_rejection"], dict(outlier_rejection=False)),
    (["--init=linear"], dict(init="linear")),
])
def test_flags_equal_cli(flags, kwargs, tmp_path):
    _, u, v, z, s = make_instance(5, n=10)
    code, out = run_cli(problem_json(u, v, z, s), tmp_path, *flags)
    assert code == 0
    check_same(rangepose.estimate(z, s, u=u, v=v, **kwargs), out)


def test_solve_sdwls_equals_cli(tmp_path):
    for seed in range(5):
        _, u, v, z, s = make_instance(20 + seed, n=6)
        code, out = run_cli(problem_json(u, v, z, s), tmp_path,
                            "--refine=none")
        assert code == 0
        r = rangepose.solve_sdwls(u, v, z, s)
        assert r.status == "ok"
        close(r.pose, pose_of(out["pose"]))
        assert r.cost == pytest.approx(out["cost"], rel=TOL, abs=TOL)
        cands = out["stages"][0]["candidates"]
        close(r.stationary_points,
              [[c["x"], c["y"], c["theta"], c["cost"]] for c in cands])
        assert list(r.is_minimum) == [c["is_minimum"] for c in cands]


def test_solve_linear_equals_cli(tmp_path):
    _, u, v, z, s = make_instance(30, n=7)
    code, out = run_cli(problem_json(u, v, z, s), tmp_path, "--refine=none",
                        "--init=linear")
    assert code == 0
    r = rangepose.solve_linear(u, v, z, s)
    close(r.pose, pose_of(out["pose"]))
    assert r.condition_number == pytest.approx(
        out["stages"][0]["condition_number"], rel=TOL)


def assert_documents_equal(a, b, path="$"):
    """Equal structure and strings; numbers equal to 1e-12 (relative to
    max(1, |b|)): Eigen's vectorised sums depend on the alignment of heap
    blocks, which differs between processes in the last bits."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and set(a) == set(b), path
        for k in b:
            if k != "seconds":
                assert_documents_equal(a[k], b[k], path + "." + k)
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_documents_equal(x, y, f"{path}[{i}]")
    elif isinstance(b, bool) or isinstance(b, str) or b is None:
        assert a == b, path
    else:
        assert abs(a - b) <= TOL * max(1.0, abs(b)), f"{path}: {a} != {b}"


@pytest.mark.parametrize("name,flags,kwargs", [
    ("two_robots.json", [], {}),
    ("two_robots_odometry.json", ["--loss=huber"], dict(loss="huber")),
    ("two_robots_correlated.json", ["--refine=none"], dict(refine=False)),
])
def test_estimate_json_equals_cli(name, flags, kwargs, tmp_path):
    path = os.path.join(source_dir(), "examples", "data", name)
    with open(path) as f:
        doc = json.load(f)
    code, out = run_cli(path, tmp_path, *flags)
    assert code == 0
    assert_documents_equal(rangepose.estimate_json(doc, **kwargs), out)
    # JSON text is accepted too.
    with open(path) as f:
        assert_documents_equal(rangepose.estimate_json(f.read(), **kwargs),
                               out)


def test_noise_free_recovers_truth():
    for seed in range(10):
        truth, u, v, z, s = make_instance(100 + seed, n=6, noise=False)
        r = rangepose.estimate(z, s, u=u, v=v)
        assert r.status == "ok", r.message
        close(r.pose, truth, tol=1e-7)
