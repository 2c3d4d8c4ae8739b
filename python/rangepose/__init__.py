"""rangepose: the relative pose of two robots from ranges and odometry.

The pose of robot 2's frame {2} in robot 1's frame {1}, as [x, y, theta]
(metres, radians), from robot-to-robot distances and each robot's own
odometry: a global SD-WLS initializer seeds a Ceres maximum-likelihood
refinement, with the marginal covariance and observability and ambiguity
checks (the C++ library's ``rangepose::Estimate``).

Quick start::

    import numpy as np, rangepose
    r = rangepose.estimate(ranges, sigmas=0.05, u=u, v=v)   # u, v: N x 2
    if r.status == "ok":
        print(r.pose, r.covariance)

Arrays may be lists, any float dtype, or strided; they are copied to
float64. Bad input raises ValueError naming the argument (and the row);
"ambiguous", "unobservable" and "solver_failure" are result statuses, not
exceptions; an internal error raises RuntimeError. The GIL is released
while solving, so calls from several threads run in parallel.
"""

import json as _json

from ._rangepose import (  # noqa: F401
    EstimateResult,
    LinearResult,
    Minimum,
    SdWlsResult,
    Stage,
    TeamMinimum,
    TeamResult,
    TeamRobotResult,
    __version__,
    solve_linear,
    solve_sdwls,
)
from . import _rangepose

__all__ = [
    "EstimateResult",
    "LinearResult",
    "Minimum",
    "SdWlsResult",
    "Stage",
    "TeamMinimum",
    "TeamResult",
    "TeamRobotResult",
    "estimate",
    "estimate_json",
    "estimate_team",
    "solve_linear",
    "solve_sdwls",
]


def estimate(ranges, sigmas=None, *, u=None, v=None, pose1=None, pose2=None,
             odom1_cov=None, odom2_cov=None, range_covariance=None,
             init="sdwls", initial_pose=None, refine=True, loss=None,
             loss_scale=2.0, outlier_rejection=True, covariance=True,
             second_pass=True):
    """Estimates the pose of frame {2} in frame {1} (``rangepose::Estimate``).

    Args:
        ranges: N measured distances (m), N >= 3.
        sigmas: N standard deviations of the ranges (m), or one for all;
            may be None when ``range_covariance`` is given.
        u: N x 2 positions of robot 1 in {1} (or give ``pose1``).
        v: N x 2 positions of robot 2 in {2} (or give ``pose2``).
        pose1, pose2: N x 3 poses (x, y, theta) of each robot in its own
            frame at the N range times; their x, y must equal u, v when
            both are given.
        odom1_cov, odom2_cov: N x 3 x 3 covariances (x, y, theta) of each
            robot's odometry increment from the previous range time to this
            one, in the previous pose's frame (row 0 is ignored). Given
            them, the odometry of both robots is used: both poses and both
            covariances are then required. Without them the positions are
            exact.
        range_covariance: N x N covariance of the ranges (replaces sigmas).
        init: "sdwls" (global SD-WLS, default), "linear" (5-distance
            method, N >= 5) or "given" (``initial_pose``).
        initial_pose: [x, y, theta], with init="given".
        refine: Ceres refinement of the maximum-likelihood cost (5), with
            covariance and the observability and ambiguity checks.
        loss: None, "huber" or "cauchy": robust loss on the whitened range
            residuals, with scale ``loss_scale`` (sigmas).
        outlier_rejection: RANSAC outlier stage (from 8 independent ranges).
        covariance: compute the marginal covariance.
        second_pass: with odometry, the relinearised SD-WLS pass.

    Returns:
        EstimateResult: ``status`` ("ok", "ambiguous", "unobservable",
        "solver_failure"), ``message``, ``pose``, ``covariance`` (3 x 3 or
        None), ``cost``, ``minima``, ``outliers``, ``stages``.

    Raises:
        ValueError: bad input (the message names the argument and row).
        RuntimeError: an internal error of the library.
    """
    return _rangepose._estimate(
        ranges, sigmas, u, v, pose1, pose2, odom1_cov, odom2_cov,
        range_covariance, init, initial_pose, bool(refine), loss,
        float(loss_scale), bool(outlier_rejection), bool(covariance),
        bool(second_pass))


def estimate_json(obj, *, init="sdwls", refine=True, loss=None,
                  loss_scale=2.0, outlier_rejection=True, covariance=True,
                  second_pass=True):
    """The ``rangepose`` command-line program on a JSON document.

    Args:
        obj: the CLI's input document (docs/format.md) as Python objects
            (dicts, lists, numbers) or as JSON text.
        init, refine, loss, loss_scale, outlier_rejection, covariance,
        second_pass: the CLI's flags --init, --refine=ceres|none, --loss,
            --loss_scale, --no_outlier_rejection, --no_covariance,
            --no_second_pass.

    Returns:
        dict: the CLI's output document ("status" "ok", "ambiguous",
        "unobservable" or "solver_failure"), exactly what the CLI writes.

    Raises:
        ValueError: bad input (the CLI's exit status 2), with its message.
        RuntimeError: an internal error (exit status 1 other than a solver
            failure).
    """
    if isinstance(obj, (bytes, bytearray)):
        text = obj.decode("utf-8")
    elif isinstance(obj, str):
        text = obj
    else:
        text = _json.dumps(obj)
    out, _status, _message = _rangepose._solve_json(
        text, init, bool(refine), loss, float(loss_scale),
        bool(outlier_rejection), bool(covariance), bool(second_pass))
    return _json.loads(out)


def estimate_team(robots, ranges, *, reference=None, covariance=True,
                  min_pair_ranges=6):
    """Every robot's odometry frame in the reference robot's frame
    (``rangepose::EstimateTeam``, docs/team.md).

    Args:
        robots: a sequence of M >= 2 robots, each a dict (the team JSON's
            fields) with "id" (a unique name), "poses" (K x 3: x, y, theta
            of its nodes in its own odometry frame, poses[0] defines it)
            and "increment_covariances" ((K - 1) x 3 x 3: the covariance of
            the increment from node k to k + 1 in node k's frame; may be
            left out when K = 1).
        ranges: R x 6 rows (from_robot, from_node, to_robot, to_node,
            range, sigma): robot indices into ``robots``, node indices into
            their poses, the distance and its standard deviation (m).
        reference: the reference robot's id (default the first robot).
        covariance: compute the marginal and joint covariances.
        min_pair_ranges: pairs with at least this many ranges are solved
            by the two-robot pipeline (>= 3).

    Returns:
        TeamResult: ``status``, ``message``, ``reference``, ``cost``,
        ``robots`` (one TeamRobotResult per input robot, reference
        included, each with ``status``, ``pose``, ``covariance``,
        ``minima``, ``lost_direction``), ``joint_covariance`` (3M x 3M or
        None), ``cross_covariance(a, b)``, ``pairs``, ``stages``.

    Raises:
        ValueError: bad input (the message names robots[r] or ranges[i]).
        RuntimeError: an internal error of the library.
    """
    ids, poses, covariances = [], [], []
    for r, robot in enumerate(robots):
        if not isinstance(robot, dict):
            raise ValueError("robots[%d]: expected a dict with \"id\", "
                             "\"poses\" and \"increment_covariances\"" % r)
        unknown = set(robot) - {"id", "poses", "increment_covariances"}
        if unknown:
            raise ValueError("robots[%d]: unknown key(s) %s (allowed: id, "
                             "poses, increment_covariances)"
                             % (r, ", ".join(sorted(map(str, unknown)))))
        if "id" not in robot or not isinstance(robot["id"], str):
            raise ValueError("robots[%d].id: expected a string" % r)
        if "poses" not in robot:
            raise ValueError("robots[%d].poses: missing" % r)
        ids.append(robot["id"])
        poses.append(robot["poses"])
        covariances.append(robot.get("increment_covariances"))
    index = 0
    if reference is not None:
        if reference not in ids:
            raise ValueError("reference: no robot has the id %r" %
                             (reference,))
        index = ids.index(reference)
    return _rangepose._estimate_team(ids, poses, covariances, ranges, index,
                                     bool(covariance), int(min_pair_ranges))
