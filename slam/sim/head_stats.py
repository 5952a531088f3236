"""Figures of a walking head's motion, to hold the synthetic walk against a real head.

Over a stretch of walking: the pace, the step frequency (the peak of the vertical
motion's spectrum), the bob (vertical motion in the gait band, peak to peak), the spread
of pitch and roll about their means, the head's yaw against the direction of travel, the
attitude's motion in the gait band, and the yaw rate's spectrum split into bands (slow
turns of the path, the gait, faster).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d
from scipy.signal import butter, sosfiltfilt, welch

from slam.trajectory import Trajectory

F64 = NDArray[np.float64]
RATE_HZ = 100.0
GAIT_BAND_HZ = (0.7, 4.0)
YAW_RATE_BANDS_HZ = ((0.0, 0.7), (0.7, 3.0), (3.0, 10.0))


@dataclass(frozen=True)
class HeadStats:
    duration_s: float
    speed_m_s: float
    step_hz: float  # the vertical bob's frequency (one per step)
    bob_pp_m: float  # vertical motion in the gait band, peak to peak (median over steps)
    pitch_range_deg: float  # 5th to 95th percentile
    pitch_std_deg: float
    roll_range_deg: float
    yaw_vs_travel_rms_deg: float  # the head's heading against the direction of travel
    gait_rms_deg: tuple[float, float, float]  # yaw, pitch, roll in the gait band
    yaw_rate_rms_deg_s: tuple[float, float, float]  # in YAW_RATE_BANDS_HZ

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _band(x: F64, lo: float, hi: float) -> F64:
    sos = butter(4, [lo, hi], btype="bandpass", fs=RATE_HZ, output="sos")
    return sosfiltfilt(sos, x, axis=0)


def _zyx(rot: F64) -> F64:
    """(N, 3) yaw (unwrapped), pitch (nose down +), roll of world <- frame rotations."""
    yaw = np.unwrap(np.arctan2(rot[:, 1, 0], rot[:, 0, 0]))
    pitch = -np.arcsin(np.clip(rot[:, 2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
    return np.column_stack([yaw, pitch, roll])


def head_stats(traj: Trajectory, t_start: float, t_end: float) -> HeadStats:
    """The figures of ``traj`` (a head- or helmet-fixed frame) over [t_start, t_end]."""
    t = np.arange(t_start, t_end, 1.0 / RATE_HZ)
    rot, pos = traj.at(t)
    angles = _zyx(rot)
    vel = np.gradient(gaussian_filter1d(pos, 0.5 * RATE_HZ, axis=0, mode="nearest"), 1.0 / RATE_HZ, axis=0)
    travel = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    speed = np.hypot(vel[:, 0], vel[:, 1])

    z = _band(pos[:, 2], *GAIT_BAND_HZ)
    nper = min(len(t), int(8 * RATE_HZ))
    f, pz = welch(z, fs=RATE_HZ, nperseg=nper, nfft=max(4096, nper))
    step_hz = float(f[np.argmax(pz)])
    cycle = max(1, round(RATE_HZ / step_hz))
    chunks = z[: len(z) // cycle * cycle].reshape(-1, cycle)
    bob = float(np.median(np.ptp(chunks, axis=1))) if len(chunks) else 0.0

    yaw_rate = np.degrees(np.gradient(angles[:, 0], 1.0 / RATE_HZ))
    f, py = welch(yaw_rate - yaw_rate.mean(), fs=RATE_HZ, nperseg=nper)
    df = f[1] - f[0]
    bands = tuple(float(np.sqrt(np.sum(py[(f >= lo) & (f < hi)]) * df)) for lo, hi in YAW_RATE_BANDS_HZ)
    off = np.degrees(np.angle(np.exp(1j * (angles[:, 0] - travel))))
    pitch, roll = np.degrees(angles[:, 1]), np.degrees(angles[:, 2])
    return HeadStats(
        duration_s=float(t[-1] - t[0]),
        speed_m_s=float(np.mean(speed)),
        step_hz=step_hz,
        bob_pp_m=bob,
        pitch_range_deg=float(np.ptp(np.percentile(pitch, [5, 95]))),
        pitch_std_deg=float(np.std(pitch)),
        roll_range_deg=float(np.ptp(np.percentile(roll, [5, 95]))),
        yaw_vs_travel_rms_deg=float(np.sqrt(np.mean((off - np.mean(off)) ** 2))),
        gait_rms_deg=tuple(float(v) for v in np.std(np.degrees(_band(angles, *GAIT_BAND_HZ)), axis=0)),  # type: ignore[arg-type]
        yaw_rate_rms_deg_s=bands,  # type: ignore[arg-type]
    )
