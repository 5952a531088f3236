"""One simulated walk: design the motion, sample the sensors, express the truth.

The simulation runs in the plan's frame; every output is then expressed in the world
frame INTERFACE.md fixes by the first IMU sample (origin at the IMU then, z up, x along
the IMU's x projected horizontally), so the truth compares with estimates without fitting.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slam.config import Config
from slam.floorplan import Box, FloorPlan, Hit, raycast
from slam.mounting import calibration_from_config
from slam.result import Step
from slam.sim.imu import ImuReadings, read_imu
from slam.sim.kinematics import HeadMotion, Kinematics
from slam.sim.lidar import read_lidar
from slam.sim.motion import design_motion
from slam.sim.scenario import Scenario
from slam.sim.steps import true_steps
from slam.trajectory import Trajectory
from slam.walk import ImuSamples, LidarSamples, Walk

F64 = NDArray[np.float64]


@dataclass
class SimResult:
    scenario: Scenario
    config: Config
    walk: Walk
    truth: Trajectory  # the IMU frame at every IMU sample's true time, world frame
    velocity: F64  # (N, 3) world frame, at the same times
    plan: FloorPlan  # world frame
    boxes: list[Box]  # world frame
    steps: list[Step]  # world frame
    info: dict[str, Any]  # truth.json
    lidar_truth: dict[str, NDArray] = field(repr=False)  # lidar_truth.npz


@dataclass(frozen=True)
class _WorldFrame:
    """world = Rz(-yaw0) (plan - p0)."""

    yaw0: float
    p0: F64

    @property
    def rot(self) -> F64:
        c, s = np.cos(-self.yaw0), np.sin(-self.yaw0)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def points(self, p: F64) -> F64:
        return (np.asarray(p) - self.p0) @ self.rot.T

    def vectors(self, v: F64) -> F64:
        return np.asarray(v) @ self.rot.T

    def plan(self, plan: FloorPlan) -> FloorPlan:
        return plan.transformed(-self.yaw0, -self.rot @ self.p0)

    def box(self, b: Box) -> Box:
        return Box(tuple(self.points(np.array(b.center))), b.size, b.yaw_deg - np.degrees(self.yaw0))  # type: ignore[arg-type]

    def step(self, s: Step) -> Step:
        x, y, z = self.points(np.array([s.x, s.y, s.z]))
        return Step(s.t, float(x), float(y), float(z), s.height_m, s.direction)


def _sample_times(duration: float, rate: float, phase: float = 0.0) -> F64:
    return phase + np.arange(int(np.floor((duration - phase) * rate)) + 1) / rate


def simulate(scenario: Scenario, seed: int | None = None, ideal: bool = False) -> SimResult:
    seed = scenario.seed if seed is None else seed
    config = scenario.load_config()
    plan = scenario.load_plan()
    boxes = scenario.boxes()
    start = (scenario.start.x, scenario.start.y, scenario.start.yaw_deg) if scenario.start else plan.start
    pivot_in_imu = np.array(scenario.motion.pivot_in_imu or config.head.pivot_in_imu, dtype=np.float64)
    rng_motion, rng_imu, rng_lidar, rng_clock = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
    )

    motion, duration, phases = design_motion(scenario.motion, plan, start, pivot_in_imu, rng_motion)
    ip, lp = config.imu_profile, config.lidar_profile

    t_imu = _sample_times(duration, ip.rate_hz)
    kin = motion(t_imu)
    imu = read_imu(t_imu, kin.omega, kin.specific_force(), ip, scenario.imu, rng_imu, ideal)

    t_lidar = _sample_times(duration, lp.rate_hz, float(rng_clock.uniform(0.0, 1.0 / lp.rate_hz)))
    calib = calibration_from_config(config)
    lk = motion(t_lidar)
    origin = lk.position + lk.rotation @ calib.lidar_translation
    beam = lk.rotation @ calib.beam_in_imu()
    true_range, normal, kind = raycast(plan, origin, beam, boxes)
    incidence = np.degrees(np.arccos(np.clip(-np.einsum("ij,ij->i", normal, beam), -1.0, 1.0)))
    lidar = read_lidar(true_range, incidence, lp, rng_lidar, ideal)
    clock_offset = 0.0 if ideal else scenario.lidar.clock_offset_s

    world = _WorldFrame(
        float(np.arctan2(kin.rotation[0, 1, 0], kin.rotation[0, 0, 0])), kin.position[0].copy()
    )
    hit = origin + np.where(np.isfinite(true_range), true_range, 0.0)[:, None] * beam
    steps = [world.step(s) for s in true_steps(plan, t_lidar, hit, kind, origin)]

    walk = Walk(
        imu=ImuSamples(imu.stamps, imu.gyro, imu.accel),
        lidar=LidarSamples(t_lidar + clock_offset, lidar.range, lidar.status),
        calibration=calib,
        t0_ns=scenario.t0_s * 1_000_000_000,
        source=f"hulidar simulate {scenario.name} (seed {seed}{', ideal' if ideal else ''})",
    )
    truth = Trajectory.from_rotations(t_imu, world.rot @ kin.rotation, world.points(kin.position))
    info = _truth_info(scenario, seed, ideal, config, imu, pivot_in_imu, kin, world, phases, motion)
    info["lidar_clock_offset_s"] = clock_offset
    info["lidar_outlier_indices"] = np.flatnonzero(lidar.outlier).tolist()
    info["lidar_clutter_indices"] = np.flatnonzero(kind == Hit.OBJECT).tolist()
    info["lidar_outlier_fraction"] = float(lidar.outlier.mean()) if len(lidar.outlier) else 0.0
    info["lidar_clutter_fraction"] = float(np.mean(kind == Hit.OBJECT)) if len(kind) else 0.0
    lidar_truth = {
        "t": t_lidar,
        "stamp": walk.lidar.t,
        "true_range": true_range,
        "kind": kind,
        "incidence_deg": incidence,
        "outlier": lidar.outlier,
        "origin": world.points(origin),
        "direction": world.vectors(beam),
        "range": lidar.range,
        "status": lidar.status,
    }
    return SimResult(
        scenario=scenario,
        config=config,
        walk=walk,
        truth=truth,
        velocity=world.vectors(kin.velocity),
        plan=world.plan(plan),
        boxes=[world.box(b) for b in boxes],
        steps=steps,
        info=info,
        lidar_truth=lidar_truth,
    )


def _truth_info(
    scenario: Scenario,
    seed: int,
    ideal: bool,
    config: Config,
    imu: ImuReadings,
    pivot_in_imu: F64,
    kin: Kinematics,
    world: _WorldFrame,
    phases: list[tuple[str, float, float]],
    motion: HeadMotion,
) -> dict[str, Any]:
    def vec(v: F64) -> list[float]:
        return [float(x) for x in v]

    standing = []
    for kind, t_start, t_end in phases:
        pivot = motion(np.array([t_start])).pivot[0]
        standing.append(
            {"kind": kind, "t_start": t_start, "t_end": t_end, "pivot_world": vec(world.points(pivot))}
        )
    ip = config.imu_profile
    return {
        "scenario": scenario.name,
        "seed": seed,
        "ideal": ideal,
        "t0_ns": scenario.t0_s * 1_000_000_000,
        "duration_s": float(kin.position.shape[0] - 1) / ip.rate_hz,
        "imu_profile": ip.name,
        "lidar_profile": config.lidar_profile.name,
        "gyro_bias_start": vec(imu.gyro_bias[0]),
        "gyro_bias_end": vec(imu.gyro_bias[-1]),
        "accel_bias_start": vec(imu.accel_bias[0]),
        "accel_bias_end": vec(imu.accel_bias[-1]),
        "gyro_bias_random_walk": 0.0 if ideal else ip.gyro_bias_random_walk,
        "accel_bias_random_walk": 0.0 if ideal else ip.accel_bias_random_walk,
        "gyro_scale": vec(imu.gyro_scale),
        "accel_scale": vec(imu.accel_scale),
        "pivot_in_imu": vec(pivot_in_imu),
        "pivot_world_start": vec(world.points(kin.pivot[0])),
        "phases": standing,
        "mounting": {
            "lidar_xyz": list(config.mounting.lidar_xyz),
            "lidar_rpy_deg": list(config.mounting.lidar_rpy_deg),
        },
        "spec": scenario.model_dump(mode="json"),
    }
