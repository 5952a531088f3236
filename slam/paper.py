"""The paper's method (Hackett and Cai, "Heads-Up Lidar Imaging with Sensor Fusion"), the
baseline every later figure is compared with.

Orientation: the gyro integrated (midpoint rule; the cumulative product of the small
rotations is a parallel prefix product in numpy), from roll and pitch of gravity over
the still start and yaw 0 (the world frame of INTERFACE.md). The still start also gives
the gyro bias (its mean rate); nothing estimates the bias after it: the paper calibrates
the gyro "once during the development stage" and names its drift as the main error. The
paper improves the pose with "a Kalman filter using the accelerometer and gyroscope";
here that is a tilt correction: the gravity direction the accelerometer measures pulls
the gyro's roll and pitch (never yaw, which gravity does not see) with the time constant
``paper.tilt_time_constant_s``, while the specific force, less the lever-arm
acceleration of a head turning about its pivot, has a norm within ``paper.tilt_gate_m_s2``
of g. A one-state Kalman filter per tilt axis with constant noise has a constant
steady-state gain, i.e. this first-order filter; in its small-angle form it is linear,
so it runs as one IIR filter over the whole walk.

Points (equations 1-4 in 3-D, with the lever arm): the head turns about a pivot c fixed
in the world ("no movement other than rotation"), so the IMU is at
p(t) = R(t)(-c) + R0 c and a ray's point is p + R (lidar + r beam).

The virtual cane (equations 5-9): h3 = (l + c) sin(phi) is the height of the pivot over
the floor point (here the vertical part of the ray from the pivot, its general 3-D form);
h2, the head's vertical displacement, integrates twice the vertical acceleration of the
pivot (gravity and the lever arm's turning acceleration removed; eq. 6-8 with the full
rotation instead of pitch alone), each integral high-passed at ``paper.h2_highpass_hz``
(causal, from rest): the drift control the paper gets from its filter. h2 counts only
while walking (slam.activity; standing sweeps assume rotation alone, as the paper does).
Then s = (h1 + h2) - h3, h1 the mean of h3 over the first second of floor rays. h2 is
carried in p(t), so s is the height of a floor point over the starting floor, whichever
trajectory placed it: `detect_steps` (0.5 s sliding-window means, the gradient between
adjacent windows against a threshold) runs on the floor points of any method's result.
The paper's own run looks for bumps only while walking, "pointing the Lidar to the
ground" (every downward ray near the floor's height is then floor), not in sweeps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import cumulative_trapezoid
from scipy.signal import butter, lfilter, savgol_filter, sosfilt
from scipy.spatial.transform import Rotation

from slam import so3
from slam.activity import moving_mask
from slam.config import Config, PaperSettings
from slam.errors import ProcessingError
from slam.mapper import FLOOR_LABELS, label_points, ray_points
from slam.result import Label, ProcessResult, Step
from slam.stationary import stationary_mask
from slam.trajectory import Trajectory
from slam.walk import F64, ImuSamples, Walk

_MIN_GRAVITY_SAMPLES = 20  # without a still start, gravity from the first samples
_DERIVATIVE_WINDOW_S = 0.05  # Savitzky-Golay window for the angular acceleration
# the moving mask's onset lags the first steps by up to its window and the gait's ramp-up
_WALK_LEAD_S = 4.0
_DOWN_DEG = 10.0  # a beam this far below the horizon while walking is on the floor
_FLOOR_GATE_M = 0.5  # ... unless its point is further than this from the floor's height
_ONSET_TRIM = 0.25  # of the stationary window, dropped from the end of the still start


@dataclass(frozen=True)
class StillStart:
    samples: int  # IMU samples in the still stretch at the start (0: none)
    gyro_bias: F64  # (3,) rad/s
    gravity: float  # m/s², the measured norm of the specific force at rest
    rotation: F64  # (3, 3) world<-IMU at the first sample


def still_start(imu: ImuSamples, config: Config) -> StillStart:
    """Gravity (roll, pitch), the gyro bias and g from the still stretch at the start."""
    if len(imu) < _MIN_GRAVITY_SAMPLES:
        raise ProcessingError(f"{len(imu)} IMU samples: too few to find gravity")
    mask = stationary_mask(
        imu, config.smoother.stationary_gyro_rad_s, min_duration_s=config.smoother.stationary_min_s
    )
    n = (int(np.argmin(mask)) or len(mask)) if mask[0] else 0
    # a still window tolerates the slow onset of the motion at its end: leave it out
    period = float(np.median(np.diff(imu.t)))
    n -= min(n // 2, round(_ONSET_TRIM * config.smoother.stationary_min_s / period))
    f = imu.accel[: max(n, _MIN_GRAVITY_SAMPLES)].mean(axis=0)
    bias = imu.gyro[:n].mean(axis=0) if n else np.zeros(3)
    roll = np.arctan2(f[1], f[2])
    pitch = np.arctan2(-f[0], np.hypot(f[1], f[2]))
    rot = Rotation.from_euler("ZYX", [0.0, pitch, roll]).as_matrix()
    return StillStart(n, bias, float(np.linalg.norm(f)), rot)


def _prefix_product(q: F64) -> F64:
    """q[0] q[1] ... q[i] for every i, in log2(N) vectorised passes (Hillis-Steele)."""
    out = q.copy()
    step = 1
    while step < len(out):
        out[step:] = so3.quat_mul(out[:-step], out[step:])
        out /= np.linalg.norm(out, axis=1, keepdims=True)
        step *= 2
    return out


def integrate_gyro(t: F64, rate: F64, start: F64) -> F64:
    """World<-IMU rotations (N, 3, 3) at ``t`` from bias-free rates (N, 3), midpoint rule."""
    increments = so3.quat_from_rotvec(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)[:, None])
    q = np.vstack([[0.0, 0.0, 0.0, 1.0], increments])
    return start @ so3.matrix_from_quat(_prefix_product(q))


def lever_arm_acceleration(t: F64, rate: F64, pivot_in_imu: F64) -> F64:
    """Acceleration (IMU frame) of the IMU turning about a pivot fixed in the world:
    dω/dt × r + ω × (ω × r), r from the pivot to the IMU."""
    r = -np.asarray(pivot_in_imu, dtype=np.float64)
    dt = float(np.median(np.diff(t)))
    window = max(5, 2 * round(_DERIVATIVE_WINDOW_S / dt / 2) + 1)
    if len(t) <= window:
        return np.cross(rate, np.cross(rate, r))
    alpha = savgol_filter(rate, window, 2, deriv=1, delta=dt, axis=0)
    return np.cross(alpha, r) + np.cross(rate, np.cross(rate, r))


def tilt_correct(rot: F64, t: F64, force: F64, gravity: float, settings: PaperSettings) -> F64:
    """Rotations with roll and pitch pulled toward the measured gravity (``force``: the
    specific force less the lever-arm acceleration, IMU frame)."""
    up = np.einsum("nij,nj->ni", rot, force)
    norm = np.linalg.norm(force, axis=1)
    use = np.abs(norm - gravity) < settings.tilt_gate_m_s2
    if not use.any():
        return rot
    # the small rotation taking the measured up onto +z: up × e_z (horizontal)
    error = np.column_stack([up[:, 1], -up[:, 0]]) / norm[:, None]
    gain = float(np.median(np.diff(t))) / settings.tilt_time_constant_s
    filtered = lfilter([gain], [1.0, gain - 1.0], error[use], axis=0)
    last = np.cumsum(use) - 1  # the correction holds between usable samples
    c = np.where(last[:, None] >= 0, filtered[np.maximum(last, 0)], 0.0)
    correction = Rotation.from_rotvec(np.column_stack([c, np.zeros(len(c))])).as_matrix()
    return correction @ rot


def _highpass(x: F64, fs: float, cutoff_hz: float) -> F64:
    # causal, from rest: the walk starts still, and a zero-phase filter's end transients
    # at this cutoff would reach tens of seconds into the walk
    sos = butter(2, cutoff_hz, btype="highpass", fs=fs, output="sos")
    return sosfilt(sos, x)


def head_height(t: F64, vertical_accel: F64, cutoff_hz: float) -> F64:
    """h2: the double integral of the vertical acceleration, each integral high-passed."""
    fs = 1.0 / float(np.median(np.diff(t)))
    if len(t) < 16 or cutoff_hz >= 0.5 * fs:
        return np.zeros(len(t))
    velocity = _highpass(cumulative_trapezoid(vertical_accel, t, initial=0.0), fs, cutoff_hz)
    return _highpass(cumulative_trapezoid(velocity, t, initial=0.0), fs, cutoff_hz)


def walking_stretches(imu: ImuSamples) -> list[tuple[int, int]]:
    """[start, end) IMU sample ranges of walking, each begun ``_WALK_LEAD_S`` before the
    moving mask says so (while still standing: the pivot is then at rest)."""
    moving = moving_mask(imu)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(np.int8), [0]])))
    lead = round(_WALK_LEAD_S / float(np.median(np.diff(imu.t))))
    out: list[tuple[int, int]] = []
    for begin, end in zip(edges[::2], edges[1::2], strict=True):
        out.append((max(out[-1][1] if out else 0, begin - lead), int(end)))
    return out


def walking_head_height(
    t: F64, vertical_accel: F64, stretches: list[tuple[int, int]], cutoff_hz: float
) -> F64:
    """h2: integrated from rest over each walking stretch, from the height the last one
    left, and held while standing (the sweeps assume "no movement other than rotation")."""
    h2 = np.zeros(len(t))
    for start, end in stretches:
        held = h2[start - 1] if start else 0.0
        h2[start:end] = held + head_height(t[start:end], vertical_accel[start:end], cutoff_hz)
        h2[end:] = h2[end - 1]
    return h2


def _walking(t_imu: F64, stretches: list[tuple[int, int]], t: F64) -> NDArray[np.bool_]:
    """Whether each time ``t`` lies in a walking stretch."""
    i = np.clip(np.searchsorted(t_imu, t), 0, len(t_imu) - 1)
    mask = np.zeros(len(t_imu), dtype=bool)
    for start, end in stretches:
        mask[start:end] = True
    return mask[i]


def estimate(walk: Walk, config: Config) -> tuple[Trajectory, StillStart, list[tuple[int, int]]]:
    """The paper's trajectory of the IMU, one pose per IMU sample; the still start and
    the walking stretches."""
    imu = walk.imu
    start = still_start(imu, config)
    rate = imu.gyro - start.gyro_bias
    pivot = np.asarray(config.head.pivot_in_imu, dtype=np.float64)
    lever = lever_arm_acceleration(imu.t, rate, pivot)
    rot = integrate_gyro(imu.t, rate, start.rotation)
    rot = tilt_correct(rot, imu.t, imu.accel - lever, start.gravity, config.paper)
    vertical = np.einsum("nj,nj->n", rot[:, 2, :], imu.accel - lever) - start.gravity
    stretches = walking_stretches(imu)
    h2 = walking_head_height(imu.t, vertical, stretches, config.paper.h2_highpass_hz)
    position = rot @ (-pivot) + start.rotation @ pivot
    position[:, 2] += h2
    return Trajectory.from_rotations(imu.t, rot, position), start, stretches


@dataclass
class StepDetection:
    """The paper's detector on a floor profile: s(t), its window gradient, the steps."""

    t: F64  # floor rays' times
    s: F64  # step height signal (floor height over the starting floor), m
    gradient: F64  # mean of the next window minus mean of the previous one, m
    steps: list[Step] = field(default_factory=list)
    step_of_ray: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # -1: none


def detect_steps(t: F64, points: F64, settings: PaperSettings) -> StepDetection:
    """Steps in the floor points (time-ordered ``t``, ``points``) by the paper's detector."""
    n = len(t)
    w = settings.window_s
    if n == 0:
        return StepDetection(t, np.zeros(0), np.zeros(0), [], np.zeros(0, dtype=np.int64))
    first = t < t[0] + 1.0
    s = points[:, 2] - points[first, 2].mean()  # = h1 + h2 - h3
    cs = np.concatenate([[0.0], np.cumsum(s)])
    here = np.arange(1, n + 1)
    lo = np.searchsorted(t, t - w, side="right")
    hi = np.searchsorted(t, t + w, side="right")
    n_left, n_right = here - lo, hi - here
    min_n = max(3, int(0.2 * w * n / max(t[-1] - t[0], w)))  # a window mostly of dropouts says nothing
    ok = (n_left >= min_n) & (n_right >= min_n)
    left = np.where(ok, (cs[here] - cs[lo]) / np.maximum(n_left, 1), np.nan)
    right = np.where(ok, (cs[hi] - cs[here]) / np.maximum(n_right, 1), np.nan)
    gradient = right - left

    sign = np.where(np.abs(np.nan_to_num(gradient)) > settings.gradient_threshold_m, np.sign(gradient), 0)
    idx = np.flatnonzero(sign)
    steps: list[Step] = []
    step_of_ray = np.full(n, -1, dtype=np.int64)
    if len(idx) == 0:
        return StepDetection(t, s, gradient, steps, step_of_ray)
    # runs of one sign; runs of the same sign less than a window apart are one step
    breaks = (np.diff(sign[idx]) != 0) | (np.diff(t[idx]) > w)
    groups = np.split(idx, np.flatnonzero(breaks) + 1)
    floor0 = points[first, 2].mean()
    for group in groups:
        peak = group[np.argmax(np.abs(gradient[group]))]
        up = gradient[peak] > 0
        top = max(left[peak], right[peak]) + floor0
        x, y = points[peak, :2]
        steps.append(
            Step(
                float(t[peak]),
                float(x),
                float(y),
                float(top),
                float(abs(gradient[peak])),
                "up" if up else "down",
            )
        )
        near = np.abs(t - t[peak]) <= 0.5 * w
        step_of_ray[near] = len(steps) - 1
    return StepDetection(t, s, gradient, steps, step_of_ray)


def apply_detector(
    result: ProcessResult, settings: PaperSettings, eligible: NDArray[np.bool_] | None = None
) -> ProcessResult:
    """``result`` with its steps found again by the paper's detector on its floor points
    (those ``eligible``, default all; floor points near a step get the step's label,
    the others are floor)."""
    labels = result.labels.copy()
    floor = np.isin(labels, FLOOR_LABELS)
    labels[floor] = Label.FLOOR
    idx = np.flatnonzero(floor if eligible is None else floor & eligible)
    idx = idx[np.argsort(result.point_t[idx], kind="stable")]
    detection = detect_steps(result.point_t[idx], result.points[idx], settings)
    hit = detection.step_of_ray >= 0
    ups = np.array([s.direction == "up" for s in detection.steps], dtype=bool)
    labels[idx[hit]] = np.where(ups[detection.step_of_ray[hit]], Label.STEP_UP, Label.STEP_DOWN)
    report = {**result.report, "detector": "paper", "steps_detected": len(detection.steps)}
    return replace(result, labels=labels, steps=detection.steps, report=report)


def run(walk: Walk, config: Config) -> ProcessResult:
    """The paper's method on ``walk``: trajectory, labelled map and steps."""
    t_start = time.perf_counter()
    if not walk.lidar.ok.any():
        raise ProcessingError(
            f"{walk.source}: none of the {len(walk.lidar)} lidar samples has a range: nothing to map"
        )
    trajectory, start, stretches = estimate(walk, config)
    t_estimated = time.perf_counter()
    rays = ray_points(walk, trajectory)
    labels = label_points(rays.point, rays.direction, eye_z=float(np.median(trajectory.position[:, 2])))
    # walking, the beam points at the ground: the paper takes every such ray for floor
    # (its map, with no horizontal motion, piles the treads into patches RANSAC misreads)
    # (but a range far off the floor's height is a gross outlier no window mean survives)
    walking = _walking(walk.imu.t, stretches, rays.t)
    cane = (rays.direction[:, 2] < -np.sin(np.radians(_DOWN_DEG))) & walking
    if cane.any():
        cane &= np.abs(rays.point[:, 2] - np.median(rays.point[cane, 2])) < _FLOOR_GATE_M
    labels[(labels == Label.OTHER) & cane] = Label.FLOOR
    t_mapped = time.perf_counter()
    report = {
        "still_start_s": float(walk.imu.t[start.samples - 1] - walk.imu.t[0]) if start.samples else 0.0,
        "gyro_bias_rad_s": start.gyro_bias.tolist(),
        "gravity_m_s2": start.gravity,
        "rays_used": len(rays),
    }
    if not start.samples:
        report["warning"] = "no still start: roll and pitch from the first samples, gyro bias taken as 0"
    result = ProcessResult("paper", trajectory, rays.point, rays.t, labels, [], report)
    # the bump detection is done "pointing the Lidar to the ground while walking forward"
    result = apply_detector(result, config.paper, eligible=walking)
    result.report["timings_s"] = {
        "estimate": t_estimated - t_start,
        "map": t_mapped - t_estimated,
        "steps": time.perf_counter() - t_mapped,
    }
    return result
