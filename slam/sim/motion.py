"""Designing the head's motion: control values on a uniform grid, phase after phase.

Each phase starts from the state the previous one ended in and returns the attitude
(yaw, pitch, roll; pitch positive nose down) and the pivot position at its control
times. The curves through them (slam.sim.kinematics) are smooth whatever the values,
so the designs only need to be realistic, not differentiable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from slam.floorplan import FloorPlan
from slam.sim.kinematics import HeadMotion, euler_matrices
from slam.sim.replay import eased_clock, load_recording
from slam.sim.scenario import MotionSpec, ReplayPhase, SweepPhase, WalkPhase

F64 = NDArray[np.float64]

CONTROL_HZ = 50.0
_MARGIN = 4  # control points beyond each end, so the curve's span covers the recording


@dataclass(frozen=True)
class State:
    angles: F64  # (3,) yaw, pitch, roll
    pivot: F64  # (3,)


@dataclass(frozen=True)
class Segment:
    """A phase's control values: ``angles`` and ``pivot`` (M, 3) at h-spaced times."""

    angles: F64
    pivot: F64

    def end(self) -> State:
        return State(self.angles[-1].copy(), self.pivot[-1].copy())


def min_jerk(t: F64, knots_t: F64, knots_v: F64) -> F64:
    """Minimum-jerk moves between successive (time, value) knots; held outside."""
    k = np.clip(np.searchsorted(knots_t, t, side="right") - 1, 0, len(knots_t) - 2)
    span = np.maximum(knots_t[k + 1] - knots_t[k], 1e-12)
    s = np.clip((t - knots_t[k]) / span, 0.0, 1.0)
    blend = s**3 * (10 - 15 * s + 6 * s * s)
    if knots_v.ndim > 1:
        blend = blend[:, None]
    return knots_v[k] + (knots_v[k + 1] - knots_v[k]) * blend


def smooth_noise(rng: np.random.Generator, n: int, h: float, time_scale_s: float, rms: float) -> F64:
    """Gaussian-filtered white noise with the given RMS (a slow, irregular wobble)."""
    x = gaussian_filter1d(rng.standard_normal(n), time_scale_s / h, mode="nearest")
    return x * (rms / max(float(np.std(x)), 1e-12))


def _ramp(n: int, h: float, rise_s: float) -> F64:
    """0 at the start rising smoothly to 1 after rise_s (fades a wobble in)."""
    s = np.clip(np.arange(n) * h / rise_s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def _sweep_knots(phase: SweepPhase, start_elev: float, rng: np.random.Generator) -> tuple[F64, F64]:
    """Times and [yaw offset, elevation] targets (rad) of the sweep's moves."""
    deg = np.radians
    times, values = [0.0], [np.array([0.0, start_elev])]
    side = rng.choice([-1.0, 1.0])

    def move_to(target: F64) -> None:
        delta = float(np.max(np.abs(target - values[-1])))
        speed = deg(rng.uniform(*phase.peak_speed_deg_s))
        times.append(times[-1] + max(0.25, 1.875 * delta / speed))  # min-jerk peak speed
        values.append(target)
        times.append(times[-1] + rng.uniform(*phase.dwell_s))
        values.append(target)

    while times[-1] < phase.duration_s - 3.0:
        pitch_block = phase.axis == "pitch" or (phase.axis == "mixed" and rng.random() < phase.pitch_fraction)
        if pitch_block:
            yaw = deg(rng.uniform(*phase.pitch_yaw_deg))
            lo, hi = phase.elevation_deg
            mid = (lo + hi) / 2
            for k in range(rng.integers(2, 5)):
                elev = rng.uniform(lo, mid) if k % 2 == 0 else rng.uniform(mid, hi)  # down, up, ...
                move_to(np.array([yaw, deg(elev)]))
        else:
            for _ in range(rng.integers(2, 5)):
                side = -side
                amp = rng.uniform(*phase.yaw_amplitude_deg)
                move_to(np.array([side * deg(amp), deg(rng.uniform(-4.0, 4.0))]))
    # drop the moves that would overrun, then turn back to the base heading, level
    keep = 1 + 2 * int(np.count_nonzero(np.array(times[2::2]) <= phase.duration_s - 2.5))
    del times[keep:], values[keep:]
    move_to(np.zeros(2))
    return np.array(times), np.array(values)


def sweep(phase: SweepPhase, state: State, h: float, rng: np.random.Generator) -> Segment:
    knots_t, knots_v = _sweep_knots(phase, -float(state.angles[1]), rng)
    n = round(max(phase.duration_s, knots_t[-1]) / h)
    t = h * np.arange(n)
    target = min_jerk(t, knots_t, knots_v)
    fade = _ramp(n, h, 0.5) * _ramp(n, h, 0.5)[::-1]
    wob = np.radians(phase.wobble_deg) * fade
    angles = np.column_stack(
        [
            state.angles[0] + target[:, 0] + smooth_noise(rng, n, h, 0.4, 0.3) * wob,
            -target[:, 1] + smooth_noise(rng, n, h, 0.3, 1.0) * wob,
            state.angles[2] * (1 - _ramp(n, h, 1.0)) + smooth_noise(rng, n, h, 0.5, 1.0) * wob,
        ]
    )
    return Segment(angles, np.repeat(state.pivot[None], n, axis=0))


def _walk_timeline(phase: WalkPhase, state: State) -> tuple[F64, F64, F64, float]:
    """Knot times, positions (K, 2) and headings of the path (piecewise linear, with
    jumps at corners), and the time the walking starts."""
    points = np.vstack([state.pivot[:2], np.asarray(phase.waypoints, dtype=np.float64)])
    legs = np.diff(points, axis=0)
    keep = np.hypot(legs[:, 0], legs[:, 1]) > 1e-6
    heading = np.arctan2(legs[:, 1], legs[:, 0])
    # unwrap against the current yaw, so the head turns the short way
    heading = np.unwrap(np.concatenate([[state.angles[0]], heading]))[1:]
    settle = 4.0 * phase.corner_s + 1.0  # the filters' reach: the phase ends join exactly
    turn = 0.5 + abs(heading[keep][0] - state.angles[0]) / np.radians(90.0) if keep.any() else 0.0
    times, pos, head = [0.0, settle], [points[0], points[0]], [state.angles[0], state.angles[0]]
    times.append(settle + turn)
    pos.append(points[0])
    head.append(heading[keep][0] if keep.any() else state.angles[0])
    walk_start = times[-1]
    for k, leg in enumerate(legs):
        if keep[k]:
            times.append(times[-1] + float(np.hypot(*leg)) / phase.speed_m_s)
            pos.append(points[k + 1])
            head.append(heading[k])
        # turn towards the next leg: in place during a stop, else at the corner
        dwell = phase.stops.get(k, 0.0)
        nxt = next((heading[j] for j in range(k + 1, len(legs)) if keep[j]), head[-1])
        times.append(times[-1] + max(dwell, 1e-3))
        pos.append(points[k + 1])
        head.append(nxt)
    times.append(times[-1] + settle)
    pos.append(points[-1])
    head.append(head[-1])
    return np.array(times), np.array(pos), np.array(head), walk_start


def walk(phase: WalkPhase, state: State, plan: FloorPlan, h: float, rng: np.random.Generator) -> Segment:
    knots_t, knots_p, knots_h, walk_start = _walk_timeline(phase, state)
    n = round(knots_t[-1] / h)
    t = h * np.arange(n)
    sig = phase.corner_s / h
    xy = np.column_stack([np.interp(t, knots_t, knots_p[:, k]) for k in range(2)])
    xy = gaussian_filter1d(xy, sig, axis=0, mode="nearest")
    heading = gaussian_filter1d(np.interp(t, knots_t, knots_h), sig, mode="nearest")

    speed = np.hypot(*np.gradient(xy, h, axis=0).T)
    gait = gaussian_filter1d(np.minimum(speed / phase.speed_m_s, 1.0), 0.2 / h, mode="nearest")
    step_phase = 2 * np.pi * phase.step_hz / phase.speed_m_s * np.cumsum(speed) * h
    left = np.column_stack([-np.sin(heading), np.cos(heading)])
    xy = xy + left * (phase.sway_m / 2 * gait * np.sin(step_phase / 2))[:, None]

    floor = plan.floor_z(xy)
    floor_start = plan.floor_z(state.pivot[None, :2])[0]
    floor = np.where(np.isnan(floor), floor_start, floor)
    floor = gaussian_filter1d(floor, 0.15 / h, mode="nearest")
    z = state.pivot[2] - floor_start + floor - phase.bob_m / 2 * gait * np.cos(step_phase)

    pitch_target = np.radians(phase.pitch_down_deg)
    pitch = min_jerk(t, np.array([0.0, walk_start]), np.array([state.angles[1], pitch_target]))
    fade = _ramp(n, h, 1.0)
    angles = np.column_stack(
        [
            heading
            + smooth_noise(rng, n, h, 0.8, np.radians(phase.head_turn_deg)) * fade
            + np.radians(phase.yaw_gait_deg) * gait * np.sin(step_phase / 2 + 1.2),
            pitch
            + np.radians(phase.pitch_gait_deg) * gait * np.sin(step_phase + 0.5)
            + smooth_noise(rng, n, h, 0.5, np.radians(1.0)) * fade,
            state.angles[2] * (1 - fade) + np.radians(1.5) * gait * np.sin(step_phase / 2 + 0.3),
        ]
    )
    return Segment(angles, np.column_stack([xy, z]))


def replay(phase: ReplayPhase, state: State, h: float, pivot_in_imu: F64) -> Segment:
    """The recording from rest to rest (its clock eased in and out), turned about z and
    moved so that its first pivot and heading are the state's; its first pitch and roll
    blend in from the state's over ``ease_s``."""
    rec = load_recording(phase)
    length = float(rec.t[-1])
    n = round((length + phase.ease_s) / h) + 1
    angles, imu = rec.at(eased_clock(n, h, length, phase.ease_s))
    pivot = imu + np.einsum("nij,j->ni", euler_matrices(angles), pivot_in_imu)
    turn = float(state.angles[0] - angles[0, 0])
    c, s = np.cos(turn), np.sin(turn)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pivot = state.pivot + (pivot - pivot[0]) @ rz.T
    angles[:, 0] += turn
    angles[:, 1:] += (state.angles[1:] - angles[0, 1:]) * (1.0 - _ramp(n, h, phase.ease_s))[:, None]
    return Segment(angles, pivot)


def _hold(state: State, n: int) -> Segment:
    return Segment(np.repeat(state.angles[None], n, axis=0), np.repeat(state.pivot[None], n, axis=0))


def initial_state(
    spec: MotionSpec, plan: FloorPlan, start: tuple[float, float, float], pivot_in_imu: F64
) -> State:
    """Standing at ``start`` (x, y, yaw_deg): the IMU there, at imu_height_m above the floor."""
    first = spec.phases[0]
    pitch = np.radians(first.pitch_down_deg) if isinstance(first, WalkPhase) else 0.0
    angles = np.array([np.radians(start[2]), pitch, 0.0])
    if isinstance(first, ReplayPhase):  # stand as the recording starts: no jump into it
        angles[1:] = load_recording(first).angles[0, 1:]
    floor = plan.floor_z(np.array([start[:2]]))[0]
    imu = np.array([start[0], start[1], (0.0 if np.isnan(floor) else floor) + spec.imu_height_m])
    return State(angles, imu + euler_matrices(angles[None])[0] @ pivot_in_imu)


def design_motion(
    spec: MotionSpec,
    plan: FloorPlan,
    start: tuple[float, float, float],
    pivot_in_imu: F64,
    rng: np.random.Generator,
) -> tuple[HeadMotion, float, list[tuple[str, float, float]]]:
    """The whole motion (time 0 = first IMU sample), its duration in seconds, and the
    phases as (kind, start, end) times."""
    h = 1.0 / CONTROL_HZ
    state = initial_state(spec, plan, start, pivot_in_imu)
    segments = [_hold(state, _MARGIN + round(spec.still_s / h))]
    spans = []
    done = len(segments[0].angles) - _MARGIN
    for phase in spec.phases:
        if isinstance(phase, SweepPhase):
            seg = sweep(phase, state, h, rng)
        elif isinstance(phase, WalkPhase):
            seg = walk(phase, state, plan, h, rng)
        elif isinstance(phase, ReplayPhase):
            seg = replay(phase, state, h, pivot_in_imu)
        else:
            seg = _hold(state, round(phase.duration_s / h))
        segments.append(seg)
        spans.append((phase.kind, done * h, (done + len(seg.angles) - 1) * h))
        done += len(seg.angles)
        state = seg.end()
    segments.append(_hold(state, round(spec.end_still_s / h) + _MARGIN))
    angles = np.concatenate([s.angles for s in segments])
    pivot = np.concatenate([s.pivot for s in segments])
    motion = HeadMotion(-_MARGIN * h, h, angles, pivot, pivot_in_imu)
    duration = (len(angles) - 2 * _MARGIN - 1) * h
    return motion, duration, spans
