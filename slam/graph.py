"""The smoother's factor graph, minus the range factors (those are re-made after every
association, see slam.smoother): keyframes, IMU preintegration between them, the gauge
priors of the first keyframe, and the head pivot while standing.

Keyframes sit on IMU samples (every ``stride``-th), so that preintegration needs no
partial samples. The IMU bias is a random walk in blocks of ``BIAS_BLOCK_S``: one bias
state per block, shared by the block's ``ImuFactor``s and tied to the next block's by
the random walk's covariance over the block. A bias per keyframe (CombinedImuFactor)
would add 6 dimensions to every keyframe for a change the walk cannot show within a
second (3e-5 rad/s on an ICM-20948) and slows the solve by half.
``ImuGraph.add_interval`` adds the factors of one keyframe interval and is all a
different schedule (the online mode) needs to grow the same graph.

The gyro's rotations go to ``GyroFactors`` (slam.factors.gyro), which model its scale
errors; the ImuFactors keep ``1 / GYRO_SHARE**2`` of the gyro's information, enough
to carry their accelerometer terms. They know no scale error: at a share of 1/100
(GYRO_SHARE 10) they outweighed the lidar on the scale and held it at a third of the
truth (1.41 % estimated 0.48 %, 1.23x the noise floor on sweep_office seed 7); at
1/10 000 the scale follows the lidar (tools/sweep_seeds.py).

Keys: ``x k`` pose (world <- IMU), ``v k`` velocity, ``b m`` bias of block m, ``g 0``
the gyro calibration [scale errors, bias offset], ``p 0`` the pivot in
the helmet, ``w i`` the pivot in the world during standing stretch ``i``, ``l j`` planes.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, G, P, V, W, X
from numpy.typing import NDArray

from slam.config import Config
from slam.factors.gyro import GyroFactors
from slam.init import GRAVITY, StartUp
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

BIAS_BLOCK_S = 1.0
GYRO_SHARE = 100.0
# How far the real neck strays from a fixed pivot while the head turns (m).
PIVOT_STRAY_M = 0.01
# The gauge: the first keyframe's position and yaw are fixed by the world-frame rule.
GAUGE_SIGMA = 1e-4  # tighter makes the first keyframe ill-conditioned next to the rest
# Velocity at a still start (m/s); without one, a loose prior.
STILL_VELOCITY_SIGMA = 0.01
MOVING_VELOCITY_SIGMA = 1.0
# Roll and pitch from gravity are as good as the accelerometer bias across gravity.
TILT_SIGMA_FLOOR = 1e-4


@dataclass(frozen=True)
class Keyframes:
    index: I64  # IMU sample index of each keyframe
    t: F64  # s

    def block(self, k: int) -> int:
        """The bias block of keyframe k."""
        return int((self.t[k] - self.t[0]) // BIAS_BLOCK_S)

    def __len__(self) -> int:
        return len(self.t)


def choose_keyframes(imu: ImuSamples, keyframe_hz: float) -> Keyframes:
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    stride = max(1, round(rate / keyframe_hz))
    index = np.arange(0, len(imu), stride)
    if index[-1] != len(imu) - 1:
        index = np.append(index, len(imu) - 1)
    return Keyframes(index.astype(np.int64), imu.t[index])


def imu_params(config: Config, gyro_noise_factor: float = 1.0) -> gtsam.PreintegrationParams:
    """Continuous-time covariances (densities squared) from the sensor profile, the
    gyro density times ``gyro_noise_factor``."""
    p = config.imu_profile
    params = gtsam.PreintegrationParams.MakeSharedU(GRAVITY)
    params.setGyroscopeCovariance((gyro_noise_factor * p.gyro_noise_density) ** 2 * np.eye(3))
    params.setAccelerometerCovariance(p.accel_noise_density**2 * np.eye(3))
    params.setIntegrationCovariance(1e-8 * np.eye(3))
    return params


def bias_walk_model(config: Config, duration_s: float) -> gtsam.noiseModel.Diagonal:
    """The bias random walk's spread over ``duration_s``: [accelerometer, gyro]."""
    p = config.imu_profile
    sigmas = np.sqrt(duration_s) * np.repeat([p.accel_bias_random_walk, p.gyro_bias_random_walk], 3)
    return gtsam.noiseModel.Diagonal.Sigmas(np.maximum(sigmas, 1e-9))


def bias_of(startup: StartUp) -> gtsam.imuBias.ConstantBias:
    return gtsam.imuBias.ConstantBias(startup.accel_bias, startup.gyro_bias)


class ImuGraph:
    """Builds the IMU part of the graph for one walk's keyframes."""

    def __init__(
        self,
        imu: ImuSamples,
        keyframes: Keyframes,
        config: Config,
        startup: StartUp,
    ) -> None:
        self.imu = imu
        self.keyframes = keyframes
        self.config = config
        self.startup = startup
        self.params = imu_params(config, GYRO_SHARE)
        self.graph = gtsam.NonlinearFactorGraph()
        self._pivot_model = gtsam.noiseModel.Isotropic.Sigma(3, PIVOT_STRAY_M)
        self._bias_walk = bias_walk_model(config, BIAS_BLOCK_S)

    def add_start(self, values: gtsam.Values) -> None:
        """Priors of the first keyframe: position and yaw (gauge), roll and pitch from
        gravity, velocity, bias; and the head model's prior on the pivot."""
        s = self.startup
        R0 = s.rotation
        tilt = max(TILT_SIGMA_FLOOR, float(np.sqrt(np.trace(s.accel_bias_cov) / 2.0)) / GRAVITY)
        # World-frame sigmas (roll, pitch, yaw) seen in the body tangent: R0^T S R0.
        rot_cov = R0.T @ np.diag([tilt**2, tilt**2, GAUGE_SIGMA**2]) @ R0
        pose_cov = np.zeros((6, 6))
        pose_cov[:3, :3] = rot_cov
        pose_cov[3:, 3:] = GAUGE_SIGMA**2 * np.eye(3)
        pose0 = gtsam.Pose3(gtsam.Rot3(R0), np.zeros(3))
        self.graph.add(gtsam.PriorFactorPose3(X(0), pose0, gtsam.noiseModel.Gaussian.Covariance(pose_cov)))
        v_sigma = STILL_VELOCITY_SIGMA if s.still is not None else MOVING_VELOCITY_SIGMA
        self.graph.add(
            gtsam.PriorFactorVector(V(0), np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, v_sigma))
        )
        bias_cov = np.zeros((6, 6))
        bias_cov[:3, :3] = s.accel_bias_cov + 1e-12 * np.eye(3)
        bias_cov[3:, 3:] = s.gyro_bias_cov
        self.graph.add(
            gtsam.PriorFactorConstantBias(B(0), bias_of(s), gtsam.noiseModel.Gaussian.Covariance(bias_cov))
        )
        head = self.config.head
        self.graph.add(
            gtsam.PriorFactorPoint3(
                P(0), np.array(head.pivot_in_imu), gtsam.noiseModel.Isotropic.Sigma(3, head.pivot_sigma_m)
            )
        )
        if not values.exists(P(0)):
            values.insert(P(0), np.array(head.pivot_in_imu, dtype=float))
        calib_sigma = np.concatenate(
            [
                np.full(3, max(self.config.imu_profile.gyro_scale_error, 1e-4)),
                np.sqrt(np.diag(s.gyro_bias_cov)),
            ]
        )
        self.graph.add(
            gtsam.PriorFactorVector(G(0), np.zeros(6), gtsam.noiseModel.Diagonal.Sigmas(calib_sigma))
        )
        if not values.exists(G(0)):
            values.insert(G(0), np.zeros(6))

    def preintegrate(self, k: int, bias: gtsam.imuBias.ConstantBias) -> gtsam.PreintegratedImuMeasurements:
        i0, i1 = self.keyframes.index[k], self.keyframes.index[k + 1] + 1
        imu = self.imu
        return preintegrate(self.params, bias, imu.t[i0:i1], imu.accel[i0:i1], imu.gyro[i0:i1])

    def add_interval(self, values: gtsam.Values, k: int, standing_stretch: int | None) -> None:
        """Factors between keyframes k and k + 1 (the IMU, and the pivot at k + 1 when
        standing in stretch ``standing_stretch``); values for k + 1 predicted by the
        IMU when the estimate has none yet."""
        m, m_next = self.keyframes.block(k), self.keyframes.block(k + 1)
        bias = values.atConstantBias(B(m))
        start = gtsam.NavState(values.atPose3(X(k)), values.atVector(V(k)))
        add_imu_factor(self.graph, values, k, m, self.preintegrate(k, bias), start, bias)
        add_bias_walk(self.graph, values, m, m_next, bias, self._bias_walk)
        if standing_stretch is not None:
            self.add_pivot(values, k + 1, standing_stretch)

    def add_pivot(self, values: gtsam.Values, k: int, stretch: int) -> None:
        if not values.exists(W(stretch)):
            values.insert(W(stretch), values.atPose3(X(k)).transformFrom(values.atPoint3(P(0))))
        self.graph.add(pivot_factor(k, stretch, self._pivot_model))


def preintegrate(
    params: gtsam.PreintegrationParams, bias: gtsam.imuBias.ConstantBias, t: F64, accel: F64, gyro: F64
) -> gtsam.PreintegratedImuMeasurements:
    """The IMU samples ``t`` (n,), ``accel``, ``gyro`` (n, 3) of one keyframe interval,
    both keyframes' samples included. Each step integrates the mean of its two end
    samples (the midpoint rule, as the dead reckoning and so the gyro factors and the
    rays' placement do): holding sample i until i + 1 would lag the accelerometer half a
    sample behind the gyro's rotations."""
    pim = gtsam.PreintegratedImuMeasurements(params, bias)
    acc, gyr, dt = 0.5 * (accel[1:] + accel[:-1]), 0.5 * (gyro[1:] + gyro[:-1]), np.diff(t)
    for i in range(len(dt)):  # a keyframe interval's few samples; GTSAM takes one at a time
        pim.integrateMeasurement(acc[i], gyr[i], dt[i])
    return pim


def add_imu_factor(
    graph: gtsam.NonlinearFactorGraph,
    values: gtsam.Values,
    k: int,
    block: int,
    pim: gtsam.PreintegratedImuMeasurements,
    start: gtsam.NavState,
    bias: gtsam.imuBias.ConstantBias,
) -> None:
    """The IMU between keyframes k and k + 1 on bias ``block``; k + 1's pose and velocity
    predicted from ``start`` (keyframe k's state) when ``values`` has none yet."""
    graph.add(gtsam.ImuFactor(X(k), V(k), X(k + 1), V(k + 1), B(block), pim))
    if not values.exists(X(k + 1)):
        state = pim.predict(start, bias)
        values.insert(X(k + 1), state.pose())
        values.insert(V(k + 1), state.velocity())


def add_bias_walk(
    graph: gtsam.NonlinearFactorGraph,
    values: gtsam.Values,
    block: int,
    next_block: int,
    bias: gtsam.imuBias.ConstantBias,
    model: gtsam.noiseModel.Base,
) -> None:
    """When a keyframe interval crosses into the next bias block, the random walk
    between the blocks' biases (``model``, slam.graph.bias_walk_model), and the next
    block's value from ``bias`` when ``values`` has none yet."""
    if next_block == block:
        return
    graph.add(gtsam.BetweenFactorConstantBias(B(block), B(next_block), gtsam.imuBias.ConstantBias(), model))
    if not values.exists(B(next_block)):
        values.insert(B(next_block), bias)


def pivot_factor(k: int, stretch: int, model: gtsam.noiseModel.Base) -> gtsam.NonlinearFactor:
    """Keyframe k's pose carries the head pivot ``p 0`` onto standing stretch
    ``stretch``'s pivot in the world."""
    return gtsam.ReferenceFrameFactorPoint3Pose3(P(0), X(k), W(stretch), model)


def standing_stretch_of(t: F64, standing: list[tuple[float, float]]) -> NDArray[np.int64]:
    """Per time, the index of the standing stretch it lies in, -1 when moving."""
    out = np.full(len(t), -1, dtype=np.int64)
    for i, (t0, t1) in enumerate(standing):
        out[(t >= t0) & (t <= t1)] = i
    return out


def dead_reckoned_values(
    keyframes: Keyframes, startup: StartUp, rotation: F64, position: F64, velocity: F64
) -> gtsam.Values:
    """Initial keyframe states from dead reckoning (per-sample ``rotation``,
    ``position``, ``velocity``) and the start-up bias."""
    values = gtsam.Values()
    bias = bias_of(startup)
    for k, i in enumerate(keyframes.index):
        values.insert(X(k), gtsam.Pose3(gtsam.Rot3(rotation[i]), position[i]))
        values.insert(V(k), velocity[i])
    for m in range(keyframes.block(len(keyframes) - 1) + 1):
        values.insert(B(m), bias)
    return values


def gyro_factors(keyframes: Keyframes, rotation: F64, config: Config, first: int = 0) -> GyroFactors:
    """The gyro's rotation over every keyframe interval (``rotation``: the per-sample
    dead-reckoned rotations), with the information the IMU factors leave out; the
    keyframes are ``x first``, ``x first + 1``, ..."""
    at_key = rotation[keyframes.index]
    delta = np.einsum("nji,njk->nik", at_key[:-1], at_key[1:])
    dt = np.diff(keyframes.t)
    share = 1.0 - 1.0 / GYRO_SHARE**2
    sigma = config.imu_profile.gyro_noise_density * np.sqrt(dt / share)
    keys = np.array([X(first + k) for k in range(len(keyframes))], dtype=np.int64)
    return GyroFactors(keys, G(0), delta, dt, sigma)


def build_imu_graph(
    imu: ImuSamples,
    keyframes: Keyframes,
    config: Config,
    startup: StartUp,
    values: gtsam.Values,
    standing: list[tuple[float, float]],
) -> ImuGraph:
    """The whole walk's IMU graph; ``values`` (keyframe states) gains the calibration
    variables it lacks. Preintegration uses the biases in ``values``."""
    builder = ImuGraph(imu, keyframes, config, startup)
    builder.add_start(values)
    stretch = standing_stretch_of(keyframes.t, standing)
    if stretch[0] >= 0:
        builder.add_pivot(values, 0, int(stretch[0]))
    for k in range(len(keyframes) - 1):
        s = int(stretch[k + 1])
        builder.add_interval(values, k, s if s >= 0 else None)
    return builder
