"""Shared helpers of the Python tests: seeded instances and the CLI."""
import json
import os
import subprocess

import numpy as np
import pytest

import rangepose


def make_instance(seed, n=8, sigma=0.05, spread=5.0, offset=(3.0, -2.0),
                  heading=0.7, noise=True):
    """Two robots with positions in +-spread around their own origins; the
    truth is frame {2} in frame {1}. Returns (truth, u, v, ranges, sigmas)."""
    rng = np.random.default_rng(seed)
    truth = np.array([offset[0], offset[1], heading])
    u = rng.uniform(-spread, spread, size=(n, 2))
    v = rng.uniform(-spread, spread, size=(n, 2))
    c, s = np.cos(heading), np.sin(heading)
    rot = np.array([[c, -s], [s, c]])
    g = truth[:2] + v @ rot.T
    ranges = np.linalg.norm(g - u, axis=1)
    if noise:
        ranges = ranges + sigma * rng.standard_normal(n)
    return truth, u, v, np.abs(ranges), np.full(n, sigma)


def problem_json(u, v, ranges, sigmas):
    return {"measurements": [
        {"u": [float(a) for a in u[i]], "v": [float(a) for a in v[i]],
         "range": float(ranges[i]), "sigma": float(sigmas[i])}
        for i in range(len(ranges))]}


def cli_path():
    path = os.environ.get("RANGEPOSE_CLI")
    if not path or not os.path.exists(path):
        pytest.skip("RANGEPOSE_CLI (the rangepose program) is not set")
    return path


def run_cli(doc, tmp_path, *flags):
    """Runs the CLI on `doc` (dict or path); returns (exit code, output)."""
    if isinstance(doc, dict):
        path = tmp_path / "input.json"
        path.write_text(json.dumps(doc))
    else:
        path = doc
    proc = subprocess.run([cli_path(), "--input=" + str(path), *flags],
                          capture_output=True, text=True, check=False)
    return proc.returncode, json.loads(proc.stdout)


def source_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.environ.get("RANGEPOSE_SOURCE_DIR",
                          os.path.join(here, "..", ".."))


def odometry_arrays(doc):
    """The arrays of estimate() from a CLI document with odometry."""
    ms = doc["measurements"]
    n = len(ms)
    pose1 = np.array([m["pose1"] for m in ms])
    pose2 = np.array([m["pose2"] for m in ms])
    odom1 = np.zeros((n, 3, 3))
    odom2 = np.zeros((n, 3, 3))
    for i in range(1, n):
        odom1[i] = ms[i]["odom1_cov"]
        odom2[i] = ms[i]["odom2_cov"]
    ranges = np.array([m["range"] for m in ms])
    sigmas = np.array([m["sigma"] for m in ms])
    return dict(ranges=ranges, sigmas=sigmas, pose1=pose1, pose2=pose2,
                odom1_cov=odom1, odom2_cov=odom2)


def compose(a, b):
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1],
                     a[2] + b[2]])


def make_odometry_instance(seed, n=200, sigma=0.05, step=0.3,
                           truth=(4.0, -3.0, 1.1)):
    """Two robots on random walks, each with noisy odometry (increment
    covariance Q); ranges between the true positions. Returns (truth,
    estimate() keyword arguments)."""
    rng = np.random.default_rng(seed)
    q = np.diag([0.02**2, 0.02**2, 0.01**2])
    chol = np.linalg.cholesky(q)
    out = {}
    true_positions = []
    for k in (1, 2):
        true_pose = np.zeros(3)
        odo_pose = np.zeros(3)
        poses, positions = [odo_pose.copy()], [true_pose[:2].copy()]
        for _ in range(n - 1):
            inc = np.array([step, 0.0, rng.normal(0.0, 0.3)])
            true_pose = compose(true_pose, inc)
            odo_pose = compose(odo_pose, inc + chol @ rng.standard_normal(3))
            poses.append(odo_pose.copy())
            positions.append(true_pose[:2].copy())
        out[f"pose{k}"] = np.array(poses)
        cov = np.tile(q, (n, 1, 1))
        cov[0] = 0.0
        out[f"odom{k}_cov"] = cov
        true_positions.append(np.array(positions))
    truth = np.array(truth)
    c, s = np.cos(truth[2]), np.sin(truth[2])
    g = truth[:2] + true_positions[1] @ np.array([[c, -s], [s, c]]).T
    ranges = np.linalg.norm(g - true_positions[0], axis=1)
    out["ranges"] = np.abs(ranges + sigma * rng.standard_normal(n))
    out["sigmas"] = np.full(n, sigma)
    return truth, out


@pytest.fixture
def instance():
    return make_instance(seed=1)


__all__ = ["make_instance", "problem_json", "run_cli", "rangepose",
           "source_dir", "odometry_arrays", "make_odometry_instance"]
