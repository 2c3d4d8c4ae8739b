"""rangepose.estimate_team against the truth of simulated teams and against
the rangepose program (team JSON input) on the same team."""
import json
import subprocess

import numpy as np
import pytest

import rangepose
from conftest import cli_path, compose


def make_team(seed, robots=3, nodes=15, sigma=0.05, noise=True):
    """Robots on random walks (true frames random), each with odometry of
    covariance Q per increment (exact when noise is False); a range between
    every pair at every node time. Returns (true frames in robot 0's frame,
    robots, ranges)."""
    rng = np.random.default_rng(seed)
    q = np.diag([0.02**2, 0.02**2, 0.01**2])
    chol = np.linalg.cholesky(q)
    frames = [np.zeros(3)] + [
        np.array([rng.uniform(-3, 3), rng.uniform(-3, 3),
                  rng.uniform(-np.pi, np.pi)]) for _ in range(robots - 1)]
    world, team = [], []
    for r in range(robots):
        true_pose, odo_pose = np.zeros(3), np.zeros(3)
        poses, positions = [odo_pose.copy()], [frames[r][:2].copy()]
        for _ in range(nodes - 1):
            inc = np.array([0.3, 0.0, rng.normal(0.0, 0.4)])
            true_pose = compose(true_pose, inc)
            odo_pose = compose(
                odo_pose, inc + (chol @ rng.standard_normal(3) if noise
                                 else 0.0))
            poses.append(odo_pose.copy())
            positions.append(compose(frames[r], true_pose)[:2])
        team.append({"id": "ABCDEFGH"[r], "poses": np.array(poses),
                     "increment_covariances": np.tile(q, (nodes - 1, 1, 1))})
        world.append(np.array(positions))
    rows = []
    for a in range(robots):
        for b in range(a + 1, robots):
            for k in range(nodes):
                d = np.linalg.norm(world[a][k] - world[b][k])
                if noise:
                    d += sigma * rng.standard_normal()
                rows.append([a, k, b, k, abs(d), sigma])
    return frames, team, np.array(rows)


def difference(a, b):
    d = np.asarray(a) - np.asarray(b)
    d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
    return d


def test_recovers_a_noise_free_team():
    frames, team, ranges = make_team(3, noise=False)
    r = rangepose.estimate_team(team, ranges)
    assert r.status == "ok", r.message
    assert r.reference == "A"
    assert [robot.id for robot in r.robots] == ["A", "B", "C"]
    for k in range(1, 3):
        assert r.robots[k].status == "ok"
        assert np.linalg.norm(difference(r.robots[k].pose, frames[k])) < 1e-6
        assert r.robots[k].covariance.shape == (3, 3)
        assert len(r.robots[k].minima) == 1
    assert r.joint_covariance.shape == (9, 9)
    np.testing.assert_allclose(r.cross_covariance(1, 1),
                               r.robots[1].covariance)
    np.testing.assert_allclose(r.cross_covariance(1, 2),
                               r.joint_covariance[3:6, 6:9])


def test_noisy_team_within_three_sigma_and_named_reference():
    frames, team, ranges = make_team(5)
    r = rangepose.estimate_team(team, ranges, reference="B")
    assert r.reference == "B"
    # Frames in B's frame: F_B^-1 F_k.
    fb = frames[1]
    c, s = np.cos(fb[2]), np.sin(fb[2])
    for k in (0, 2):
        robot = r.robots[k]
        assert robot.status == "ok", robot.message
        t = np.array([[c, s], [-s, c]]) @ (frames[k][:2] - fb[:2])
        truth = np.array([t[0], t[1], frames[k][2] - fb[2]])
        d = difference(robot.pose, truth)
        assert d @ np.linalg.solve(robot.covariance, d) < 14.16
    assert r.robots[1].status == "ok"
    np.testing.assert_allclose(r.robots[1].pose, [0.0, 0.0, 0.0])


def test_same_answers_as_the_program_on_the_team_json(tmp_path):
    _, team, ranges = make_team(7)
    doc = {
        "robots": [{"id": t["id"], "poses": t["poses"].tolist(),
                    "increment_covariances":
                        t["increment_covariances"].tolist()} for t in team],
        "ranges": [{"from": team[int(g[0])]["id"], "from_node": int(g[1]),
                    "to": team[int(g[2])]["id"], "to_node": int(g[3]),
                    "range": float(g[4]), "sigma": float(g[5])}
                   for g in ranges],
    }
    path = tmp_path / "team.json"
    path.write_text(json.dumps(doc))
    proc = subprocess.run([cli_path(), "--input=" + str(path)],
                          capture_output=True, text=True, check=False)
    out = json.loads(proc.stdout)
    r = rangepose.estimate_team(team, ranges)
    assert proc.returncode == (0 if r.status == "ok" else 3 if
                               r.status == "unobservable" else 4)
    assert out["status"] == r.status
    by_id = {robot.id: robot for robot in r.robots}
    assert len(out["robots"]) == 2
    for o in out["robots"]:
        robot = by_id[o["id"]]
        assert o["status"] == robot.status
        pose = [o["pose"]["x"], o["pose"]["y"], o["pose"]["theta"]]
        np.testing.assert_allclose(pose, robot.pose, atol=1e-9)
        np.testing.assert_allclose(np.array(o["covariance"]),
                                   robot.covariance, rtol=1e-6, atol=1e-12)
        assert len(o["minima"]) == len(robot.minima)
    assert out["cost"] == pytest.approx(r.cost, rel=1e-9)


def test_lists_work_and_a_lone_robot_is_unobservable():
    _, team, ranges = make_team(9, robots=3)
    keep = [g for g in ranges.tolist() if 2 not in (g[0], g[2])]
    lists = [{"id": t["id"], "poses": t["poses"].tolist(),
              "increment_covariances": t["increment_covariances"].tolist()}
             for t in team]
    r = rangepose.estimate_team(lists, keep)
    assert r.status == "unobservable"
    assert r.robots[1].status == "ok"
    assert r.robots[2].status == "unobservable"
    assert r.robots[2].pose is None
    assert "not connected" in r.robots[2].message


def test_bad_input_raises_value_error_naming_the_field():
    _, team, ranges = make_team(11, robots=2, nodes=6)
    bad = [dict(team[0]), dict(team[1])]
    bad[1]["poses"] = team[1]["poses"][:, :2]
    with pytest.raises(ValueError, match=r"robots\[1\]\.poses: expected shape"):
        rangepose.estimate_team(bad, ranges)
    bad = [dict(team[0]), dict(team[1])]
    bad[0]["increment_covariances"] = team[0]["increment_covariances"][:2]
    with pytest.raises(ValueError,
                       match=r"robots\[0\]\.increment_covariances"):
        rangepose.estimate_team(bad, ranges)
    with pytest.raises(ValueError, match=r"ranges: expected shape"):
        rangepose.estimate_team(team, ranges[:, :5])
    g = ranges.copy()
    g[2, 2] = 5
    with pytest.raises(ValueError, match=r"ranges\[2\], column 2"):
        rangepose.estimate_team(team, g)
    g = ranges.copy()
    g[3, 5] = -1.0
    with pytest.raises(ValueError, match=r"ranges\[3\]\.sigma"):
        rangepose.estimate_team(team, g)
    with pytest.raises(ValueError, match=r"reference"):
        rangepose.estimate_team(team, ranges, reference="Z")
    with pytest.raises(ValueError, match=r"robots\[0\]: unknown key"):
        rangepose.estimate_team([dict(team[0], odometry={}), team[1]], ranges)
