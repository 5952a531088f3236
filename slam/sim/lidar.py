"""What the single-beam lidar reads along its true beam (LidarProfile).

From the ray cast (true range, incidence): beyond max range or at grazing incidence the
sensor sees no return, below min range it is too close; otherwise the range gets noise
that grows with range and is quantised to the resolution. Random dropouts turn returns
into no return, and rare outliers report a uniform random range (flagged in the truth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.config import LidarProfile
from slam.walk import RangeStatus

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class LidarReadings:
    range: F64  # (M,) m, meaningful where status is OK
    status: NDArray[np.uint8]  # (M,) RangeStatus
    outlier: NDArray[np.bool_]  # (M,) the range is a random outlier


def read_lidar(
    true_range: F64,
    incidence_deg: F64,
    profile: LidarProfile,
    rng: np.random.Generator,
    ideal: bool = False,
) -> LidarReadings:
    m = len(true_range)
    status = np.full(m, RangeStatus.OK, dtype=np.uint8)
    status[~(true_range <= profile.max_range) | (incidence_deg > profile.max_incidence_deg)] = (
        RangeStatus.NO_RETURN
    )
    status[true_range < profile.min_range] = RangeStatus.TOO_CLOSE
    measured = np.where(status == RangeStatus.OK, true_range, 0.0)
    outlier = np.zeros(m, dtype=bool)
    if not ideal:
        sigma = profile.sigma + profile.sigma_per_m * measured
        measured = measured + rng.standard_normal(m) * sigma
        if profile.resolution > 0:
            measured = np.round(measured / profile.resolution) * profile.resolution
        status[(rng.random(m) < profile.dropout_rate) & (status == RangeStatus.OK)] = RangeStatus.NO_RETURN
        outlier = rng.random(m) < profile.outlier_rate
        measured = np.where(outlier, rng.uniform(profile.min_range, profile.max_range, m), measured)
        status[outlier] = RangeStatus.OK
        # noise can push a short range below the minimum
        status[(measured < profile.min_range) & (status == RangeStatus.OK)] = RangeStatus.TOO_CLOSE
    measured = np.where(status == RangeStatus.OK, measured, 0.0)
    return LidarReadings(measured, status, outlier)
