"""Argument handling: shapes, dtypes, lists, strides, and bad input."""
import numpy as np
import pytest

import rangepose
from conftest import make_instance


def test_lists_float32_and_strided_arrays_give_the_same_answer(instance):
    _, u, v, z, s = instance
    ref = rangepose.estimate(z, s, u=u, v=v)
    as_lists = rangepose.estimate(z.tolist(), s.tolist(), u=u.tolist(),
                                  v=v.tolist())
    assert np.array_equal(as_lists.pose, ref.pose)
    # Non-contiguous views: every other column of a wider array.
    wide_u = np.zeros((len(z), 4))
    wide_u[:, ::2] = u
    wide_v = np.asfortranarray(v)
    strided = rangepose.estimate(z, s, u=wide_u[:, ::2], v=wide_v)
    assert np.array_equal(strided.pose, ref.pose)
    f32 = rangepose.estimate(z.astype(np.float32), s.astype(np.float32),
                             u=u.astype(np.float32), v=v.astype(np.float32))
    assert f32.status == "ok"
    assert np.allclose(f32.pose, ref.pose, atol=1e-3)
    scalar_sigma = rangepose.estimate(z, 0.05, u=u, v=v)
    assert np.array_equal(scalar_sigma.pose, ref.pose)


@pytest.mark.parametrize("kwargs,fragment", [
    (dict(u=np.zeros((8, 3))), "u: expected shape (N = 8, 2), got (8, 3)"),
    (dict(v=np.zeros((7, 2))), "v: expected shape (N = 8, 2), got (7, 2)"),
    (dict(u=np.zeros(16)), "u: expected shape (N = 8, 2), got (16,)"),
    (dict(sigmas=np.ones(3)), "sigmas: expected shape (N = 8,), got (3,)"),
    (dict(u="abc"), "u: expected an array of numbers"),
    (dict(u=None), "u: required"),
    (dict(sigmas=None), "sigmas: required unless range_covariance"),
    (dict(range_covariance=np.eye(7)),
     "range_covariance: expected shape (N = 8, N = 8), got (7, 7)"),
    (dict(loss="l1"), "loss: expected None, \"huber\" or \"cauchy\""),
    (dict(init="magic"), "init: expected"),
    (dict(init="given"), "initial_pose: required"),
    (dict(pose1=np.zeros((8, 2))), "pose1: expected shape (N = 8, 3)"),
    (dict(odom1_cov=np.zeros((8, 3))),
     "odom1_cov: expected shape (N = 8, 3, 3)"),
])
def test_bad_shapes_name_the_argument(instance, kwargs, fragment):
    _, u, v, z, s = instance
    args = dict(sigmas=s, u=u, v=v)
    args.update(kwargs)
    sigmas = args.pop("sigmas")
    with pytest.raises(ValueError) as e:
        rangepose.estimate(z, sigmas, **args)
    assert fragment in str(e.value)


@pytest.mark.parametrize("field,index,value,fragment", [
    ("ranges", 2, np.nan, "ranges[2]"),
    ("ranges", 0, -1.0, "ranges[0]"),
    ("sigmas", 4, 0.0, "sigmas[4]"),
    ("sigmas", 1, np.inf, "sigmas[1]"),
    ("u", 3, np.nan, "u[3]"),
    ("v", 5, np.inf, "v[5]"),
])
def test_bad_values_name_field_and_index(instance, field, index, value,
                                         fragment):
    _, u, v, z, s = instance
    arrays = dict(ranges=z.copy(), sigmas=s.copy(), u=u.copy(), v=v.copy())
    target = arrays[field]
    if target.ndim == 1:
        target[index] = value
    else:
        target[index, 0] = value
    with pytest.raises(ValueError) as e:
        rangepose.estimate(arrays["ranges"], arrays["sigmas"], u=arrays["u"],
                           v=arrays["v"])
    assert fragment in str(e.value), str(e.value)
    with pytest.raises(ValueError) as e:
        rangepose.solve_sdwls(arrays["u"], arrays["v"], arrays["ranges"],
                              arrays["sigmas"])
    assert fragment in str(e.value), str(e.value)


def test_too_few_ranges():
    with pytest.raises(ValueError, match="measurements"):
        rangepose.solve_sdwls(np.zeros((2, 2)), np.zeros((2, 2)), [1.0, 2.0],
                              [0.1, 0.1])


def test_odometry_needs_both_robots(instance):
    _, u, v, z, s = instance
    n = len(z)
    pose1 = np.column_stack([u, np.zeros(n)])
    pose2 = np.column_stack([v, np.zeros(n)])
    cov = np.tile(np.eye(3) * 1e-3, (n, 1, 1))
    with pytest.raises(ValueError, match=r"odom2_cov\[1\]: missing"):
        rangepose.estimate(z, s, pose1=pose1, pose2=pose2, odom1_cov=cov)
    with pytest.raises(ValueError, match=r"pose2\[0\]: missing"):
        rangepose.estimate(z, s, u=u, v=v, pose1=pose1, odom1_cov=cov,
                           odom2_cov=cov)
    bad = cov.copy()
    bad[3] = -np.eye(3)
    with pytest.raises(ValueError, match=r"odom1_cov\[3\]"):
        rangepose.estimate(z, s, pose1=pose1, pose2=pose2, odom1_cov=bad,
                           odom2_cov=cov)


def test_pose_must_agree_with_position(instance):
    _, u, v, z, s = instance
    pose1 = np.column_stack([u + 1.0, np.zeros(len(z))])
    with pytest.raises(ValueError, match=r"pose1\[0\]'s x, y disagrees with "
                                         r"u\[0\]"):
        rangepose.estimate(z, s, u=u, v=v, pose1=pose1)


def test_estimate_json_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="measurements"):
        rangepose.estimate_json({"measurements": []})
    with pytest.raises(ValueError, match=r"measurements\[0\]\.range"):
        rangepose.estimate_json({"measurements": [
            {"u": [0, 0], "v": [0, 0], "range": "x", "sigma": 1}] * 3})
    with pytest.raises(ValueError, match="invalid JSON"):
        rangepose.estimate_json("{not json")
    with pytest.raises(ValueError, match="loss_scale"):
        rangepose.estimate_json("{}", loss="huber", loss_scale=-1.0)


def test_given_initial_pose(instance):
    truth, u, v, z, s = instance
    r = rangepose.estimate(z, s, u=u, v=v, init="given", initial_pose=truth)
    assert r.status == "ok"
    assert r.stages[-2].name == "given"
    ref = rangepose.estimate(z, s, u=u, v=v)
    assert np.allclose(r.pose, ref.pose, atol=1e-9)
