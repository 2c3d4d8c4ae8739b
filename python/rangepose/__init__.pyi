# Type stubs of the rangepose package (python/rangepose/__init__.py).
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy.typing as npt

from ._rangepose import (
    EstimateResult as EstimateResult,
    LinearResult as LinearResult,
    Minimum as Minimum,
    SdWlsResult as SdWlsResult,
    Stage as Stage,
    TeamMinimum as TeamMinimum,
    TeamResult as TeamResult,
    TeamRobotResult as TeamRobotResult,
    __version__ as __version__,
    solve_linear as solve_linear,
    solve_sdwls as solve_sdwls,
)

def estimate(
    ranges: npt.ArrayLike,
    sigmas: Optional[npt.ArrayLike] = None,
    *,
    u: Optional[npt.ArrayLike] = None,
    v: Optional[npt.ArrayLike] = None,
    pose1: Optional[npt.ArrayLike] = None,
    pose2: Optional[npt.ArrayLike] = None,
    odom1_cov: Optional[npt.ArrayLike] = None,
    odom2_cov: Optional[npt.ArrayLike] = None,
    range_covariance: Optional[npt.ArrayLike] = None,
    init: str = "sdwls",
    initial_pose: Optional[npt.ArrayLike] = None,
    refine: bool = True,
    loss: Optional[str] = None,
    loss_scale: float = 2.0,
    outlier_rejection: bool = True,
    covariance: bool = True,
    second_pass: bool = True,
) -> EstimateResult: ...
def estimate_json(
    obj: Union[Dict[str, Any], str, bytes],
    *,
    init: str = "sdwls",
    refine: bool = True,
    loss: Optional[str] = None,
    loss_scale: float = 2.0,
    outlier_rejection: bool = True,
    covariance: bool = True,
    second_pass: bool = True,
) -> Dict[str, Any]: ...

def estimate_team(
    robots: Sequence[Mapping[str, Any]],
    ranges: npt.ArrayLike,
    *,
    reference: Optional[str] = None,
    covariance: bool = True,
    min_pair_ranges: int = 6,
) -> TeamResult: ...
