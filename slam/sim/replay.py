"""A real head's trajectory as the helmet's motion (the scenario motion ``replay``).

The recording (for now the Aria glasses' closed-loop trajectory, 1 kHz) is resampled on
a uniform grid, smoothed, and handed to slam.sim.motion as control values: attitude
(yaw, pitch, roll) and the IMU's position. The simulator's splines then carry it, so the
IMU signals derive exactly from the replayed motion like from any designed one. The
helmet's IMU is the head frame of ``slam.datasets.aria`` pitched down by
``pitch_down_deg`` (as the synthetic walks hold the head), at the glasses' origin.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from slam.datasets import aria, data_dir
from slam.errors import InputError
from slam.sim.scenario import ReplayPhase

F64 = NDArray[np.float64]
GRID_HZ = 1000.0


@dataclass(frozen=True)
class Recording:
    """Uniformly resampled: times from 0, ZYX angles (yaw unwrapped) and IMU positions."""

    t: F64
    angles: F64  # (N, 3) yaw, pitch (nose down +), roll
    position: F64  # (N, 3)

    def at(self, s: F64) -> tuple[F64, F64]:
        angles = np.column_stack([np.interp(s, self.t, self.angles[:, k]) for k in range(3)])
        pos = np.column_stack([np.interp(s, self.t, self.position[:, k]) for k in range(3)])
        return angles, pos


def _zyx(rot: F64) -> F64:
    yaw = np.unwrap(np.arctan2(rot[:, 1, 0], rot[:, 0, 0]))
    return np.column_stack(
        [yaw, -np.arcsin(np.clip(rot[:, 2, 0], -1.0, 1.0)), np.arctan2(rot[:, 2, 1], rot[:, 2, 2])]
    )


def load_recording(phase: ReplayPhase) -> Recording:
    """The phase's stretch of the recording, resampled at GRID_HZ and smoothed."""
    try:
        folder = data_dir(phase.data)
    except InputError as exc:
        raise InputError(f"the motion 'replay' of the {phase.recording} recording: {exc}") from None
    return _load(phase, folder)


@lru_cache(maxsize=4)
def _load(phase: ReplayPhase, folder: Path) -> Recording:
    head = aria.head_trajectory(folder)
    end = head.t[-1] if phase.end_s is None else phase.end_s
    if not phase.start_s < end <= head.t[-1] + 1e-9:
        raise InputError(
            f"replay of {phase.recording}: start_s {phase.start_s} and end_s {end} must lie in the "
            f"recording's 0..{head.t[-1]:.2f} s, start before end"
        )
    t = np.arange(phase.start_s, end, 1.0 / GRID_HZ)
    rot, pos = head.at(t)
    c, s = np.cos(np.radians(phase.pitch_down_deg)), np.sin(np.radians(phase.pitch_down_deg))
    rot = rot @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about the head's y
    angles = _zyx(rot)
    sigma = phase.smooth_s * GRID_HZ
    if sigma > 0:
        angles = gaussian_filter1d(angles, sigma, axis=0, mode="nearest")
        pos = gaussian_filter1d(pos, sigma, axis=0, mode="nearest")
    return Recording(t - t[0], angles, pos)


def eased_clock(n: int, h: float, length_s: float, ease_s: float) -> F64:
    """Recording times for n control steps: the clock starts and ends at rest and runs at
    the recording's pace between, covering [0, length_s]; C2 at the ends (min-jerk)."""
    t = h * np.arange(n)
    total = t[-1] if n > 1 else 1.0
    u_in = np.clip(t / ease_s, 0.0, 1.0)
    u_out = np.clip((total - t) / ease_s, 0.0, 1.0)
    rate = (u_in**3 * (10 - 15 * u_in + 6 * u_in**2)) * (u_out**3 * (10 - 15 * u_out + 6 * u_out**2))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * h)])
    return s * (length_s / max(s[-1], 1e-12))
