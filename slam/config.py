"""The one typed, validated configuration object, built from YAML under ``configs/``.

Nothing else in the project reads YAML. A config file names sensor profiles by file name
(``configs/sensors/<name>.yaml``) and may override any field; an unknown key or a bad
value is a ``ConfigError`` that names the key and the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from slam.errors import HulidarError

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
DEFAULT_CONFIG = CONFIG_DIR / "default.yaml"


class ConfigError(HulidarError):
    """A configuration file that cannot be used; the message names the file and key."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Vec3 = tuple[float, float, float]


class ImuProfile(_Strict):
    """Datasheet figures of an IMU; densities are continuous-time (per sqrt(Hz))."""

    name: str
    rate_hz: float = Field(gt=0)
    gyro_range_dps: float = Field(gt=0)
    accel_range_g: float = Field(gt=0)
    gyro_noise_density: float = Field(ge=0, description="rad/s/sqrt(Hz)")
    accel_noise_density: float = Field(ge=0, description="m/s^2/sqrt(Hz)")
    gyro_bias_random_walk: float = Field(ge=0, description="rad/s^2/sqrt(Hz)")
    accel_bias_random_walk: float = Field(ge=0, description="m/s^3/sqrt(Hz)")
    gyro_bias_initial: float = Field(ge=0, description="rad/s, 1-sigma turn-on bias")
    accel_bias_initial: float = Field(ge=0, description="m/s^2, 1-sigma turn-on bias")
    gyro_scale_error: float = Field(ge=0, default=0.0, description="1-sigma fraction")
    accel_scale_error: float = Field(ge=0, default=0.0, description="1-sigma fraction")
    timestamp_jitter_s: float = Field(ge=0, default=0.0)
    gyro_lsb: float = Field(gt=0, description="rad/s per count at the configured range")
    accel_lsb: float = Field(gt=0, description="m/s^2 per count at the configured range")


class LidarProfile(_Strict):
    """Datasheet figures of a single-beam lidar."""

    name: str
    rate_hz: float = Field(gt=0)
    min_range: float = Field(gt=0)
    max_range: float = Field(gt=0)
    sigma: float = Field(ge=0, description="m, noise at short range")
    sigma_per_m: float = Field(ge=0, default=0.0, description="m of noise added per m of range")
    resolution: float = Field(ge=0, description="m, quantisation step")
    field_of_view: float = Field(gt=0, description="rad, full divergence")
    max_incidence_deg: float = Field(gt=0, le=90, default=80.0, description="beyond it: no return")
    dropout_rate: float = Field(ge=0, le=1, default=0.0)
    outlier_rate: float = Field(ge=0, le=1, default=0.0)


class Topics(_Strict):
    imu: str = "/imu/data_raw"
    lidar: str = "/lidar/range"
    mag: str = "/imu/mag"
    pressure: str = "/imu/pressure"
    tf_static: str = "/tf_static"


class Mounting(_Strict):
    """The lidar on the helmet, relative to the IMU (REP-103 axes)."""

    imu_frame: str = "imu_link"
    lidar_frame: str = "lidar_link"
    lidar_xyz: Vec3 = (0.10, 0.0, 0.03)
    lidar_rpy_deg: Vec3 = (0.0, 0.0, 0.0)


class HeadModel(_Strict):
    """The neck pivot the head turns about while standing, as a prior."""

    pivot_in_imu: Vec3 = (-0.12, 0.0, -0.15)
    pivot_sigma_m: float = Field(gt=0, default=0.05)


class SmootherSettings(_Strict):
    batch_keyframe_hz: float = Field(gt=0, default=25.0, description="the batch smoother's keyframes")
    max_iterations: int = Field(ge=1, default=30)
    association_rounds: int = Field(ge=1, default=5)
    robust_loss: Literal["huber", "cauchy"] = "huber"
    robust_k: float = Field(gt=0, default=2.0, description="in sigmas")
    association_gate_m: float = Field(gt=0, default=0.10)
    stationary_gyro_rad_s: float = Field(gt=0, default=0.02)
    stationary_min_s: float = Field(gt=0, default=0.5)


class PaperSettings(_Strict):
    """The paper's method: gyro integration and its step detector."""

    window_s: float = Field(gt=0, default=0.5)
    gradient_threshold_m: float = Field(gt=0, default=0.02)
    tilt_time_constant_s: float = Field(gt=0, default=5.0, description="accelerometer tilt correction")
    tilt_gate_m_s2: float = Field(gt=0, default=0.5, description="use accel when | |f| - g | is below")
    h2_highpass_hz: float = Field(gt=0, default=0.05, description="drift control of the double integral")


class StepSettings(_Strict):
    """The virtual cane's step detector (slam.floor_profile, slam.steps): floor rays,
    the changepoint segmentation of their heights along the path, and the step test."""

    min_depression_deg: float = Field(gt=0, lt=90, default=5.0, description="floor rays point this far down")
    min_drop_m: float = Field(gt=0, default=0.5, description="floor points lie this far below the beam")
    max_riser_m: float = Field(gt=0, default=0.3, description="points higher above the floor are not floor")
    max_heading_deg: float = Field(gt=0, le=180, default=15.0, description="floor rays point this near ahead")
    bin_m: float = Field(gt=0, default=0.02, description="footprints binned this long along the path")
    min_segment_m: float = Field(gt=0, default=0.10, description="shortest floor segment")
    min_segment_rays: int = Field(ge=2, default=8, description="fewest rays in a floor segment")
    penalty_scale: float = Field(gt=0, default=1.0, description="times 3 log(n) per change (BIC)")
    min_step_m: float = Field(gt=0, default=0.007, description="smaller jumps are no step")
    significance: float = Field(gt=0, default=5.0, description="a step's jump over its standard error")
    slope_significance: float = Field(gt=0, default=4.0, description="t value that keeps a segment's slope")
    outlier_sigmas: float = Field(gt=0, default=4.0, description="rays further off their segment's fit")
    kink_m: float = Field(gt=0, default=0.10, description="fits meeting this near their boundary: a kink")
    max_slope: float = Field(gt=0, default=0.15, description="steeper segments are no floor (risers, walls)")
    label_radius_m: float = Field(gt=0, default=0.15, description="map points this near an edge are the step")


class LidarDevice(_Strict):
    """The lidar the recorder reads (drivers/): a UART model at a pyserial URL, or a
    LIDAR-Lite at an I2C URL ``i2c:<bus>:<address>``."""

    driver: Literal[
        "tfmini_plus", "tfmini_s", "tf_luna", "tf02_pro", "tfmini", "lidarlite_v3", "lidarlite_v3hp"
    ]
    url: str = Field(description="/dev/ttyUSB0, socket://host:port, ... or i2c:1:0x62")
    baud: int = Field(gt=0, default=115200)
    rate_hz: int | None = Field(default=None, gt=0, description="frame rate to set (TF family); None: keep")
    preset: int = Field(ge=0, le=6, default=0, description="LIDAR-Lite acquisition preset")


class ImuDevice(_Strict):
    """The IMU board: accel/gyro chip at an I2C URL; ranges and rate from imu_profile."""

    driver: Literal["icm20948", "mpu9255"]
    url: str = Field(default="i2c:1:0x68")
    magnetometer: bool = True
    dlpf_cfg: int | None = Field(default=None, ge=0, le=7, description="None: the driver's default")


class BarometerDevice(_Strict):
    driver: Literal["bmp280", "bmp180"]
    url: str = Field(default="i2c:1:0x77")


class Devices(_Strict):
    """What `hulidar record` and `hulidar calibrate` read; none by default."""

    lidar: LidarDevice | None = None
    imu: ImuDevice | None = None
    barometer: BarometerDevice | None = None


class ImuCalibration(_Strict):
    """Still-period offsets from `hulidar calibrate imu`, subtracted by the recorder."""

    gyro_bias: Vec3 = (0.0, 0.0, 0.0)  # rad/s
    accel_offset: Vec3 = (0.0, 0.0, 0.0)  # m/s^2
    note: str = ""


class WalkingSettings(_Strict):
    """The walking graph (slam.walk_graph): keyframes, rounds and the gait's priors."""

    keyframe_hz: float = Field(gt=0, default=20.0, description="keyframes while walking")
    prior_hz: float = Field(gt=0, default=10.0, description="keyframes that carry the gait priors")
    rounds: int = Field(ge=0, default=3, description="solves on the segmented floor after the first")
    speed_sigma_m_s: float = Field(gt=0, default=0.15, description="speed about the stretch's pace")
    side_sigma_m_s: float = Field(gt=0, default=0.15, description="sideways velocity (sway, head turns)")
    vertical_sigma_m_s: float = Field(gt=0, default=0.3, description="vertical velocity (the bob)")
    head_height_sigma_m: float = Field(gt=0, default=0.03, description="head over the floor (the bob)")
    level_sigma_deg: float = Field(gt=0, default=0.1, description="a level floor's normal about vertical")


Vec2 = tuple[float, float]


class OnlineSettings(_Strict):
    """The online mode (slam.online.estimator): keyframes, the fixed-lag window, the rays'
    delay, the planes' priors, the IMU's silences and the gait."""

    keyframe_hz: float = Field(gt=0, default=50.0)
    lag_s: float = Field(gt=0, default=0.5, description="the fixed-lag smoother's window")
    # QR as NOTES-gtsam.md found it for ISAM2; both QR and Cholesky still meet an
    # "indeterminate system" near a plane landmark now and then (a reset).
    factorization: Literal["QR", "CHOLESKY"] = "QR"
    startup_s: float = Field(gt=0, default=1.0, description="IMU gathered for gravity and biases first")
    # A shorter gap is integrated across (the midpoint of the samples either side):
    # an overflowing FIFO loses 0.11-0.2 s (512 bytes at 375 Hz, and the read after),
    # and bridged from 0.1 s (as before 9495882) a 0.2 s gap at 2 or 5 s into the sweep of
    # tests/test_online_silence.py left the map 9.1 or 15.9 cm; integrated across 0.77 or
    # 0.71 (none lost 0.68).
    imu_gap_s: float = Field(gt=0, default=0.25, description="longer without IMU: keyframes at lidar time")
    discover_every_s: float = Field(gt=0, default=0.5, description="the ray pool searched for planes")
    ray_delay_s: float = Field(ge=0, default=0.1, description="rays tied to the planes this long after")
    finalise_after_s: float = Field(gt=0, default=0.45, description="a keyframe this old is final")
    pivot_confirm_s: float = Field(ge=0, default=0.4, description="a keyframe's pivot once standing so long")
    new_plane_sigma: Vec3 = (0.3, 0.3, 1.0)  # rad, rad, m: the batch's weak prior
    found_point_sigma_m: float = Field(gt=0, default=0.05, description="a new wall's finding points")
    found_points: int = Field(ge=1, default=25, description="... worth this many of them at most")
    returning_plane_sigma: Vec3 = (0.002, 0.002, 0.005)  # rad, rad, m: a plane known before
    bridge_rate_sigma: Vec2 = (2.0, 1.0)  # rad/s and m/s of unknown change per s without IMU
    # A silence longer than this is not bridged (a fast sweep's turn is lost in a
    # second): the lidar waits, and the orientation is found again on the planes from
    # the first reacquire_s of samples after the IMU is back (slam.online.reacquire).
    bridge_max_s: float = Field(gt=0, default=0.3, description="longest IMU silence bridged")
    reacquire_s: float = Field(gt=0, default=1.0, description="samples to find the orientation again")
    # The batch's walking.level_sigma_deg by default; its own for the online window: a
    # floor's tilt turns its rays' height into the head's place along the path, and the
    # longer the lag, the further the window slid with it (lag_s 1.0: walk_steps 4.9-7.8x
    # the batch's map error at 0.25-1 deg and this 0.1; 0.92-1.19x with all three 0.02).
    level_sigma_deg: float = Field(gt=0, default=0.1, description="a level floor's normal about vertical")
    gait_hz: float = Field(gt=0, default=25.0, description="keyframes that carry the gait priors")
    gait_vertical_sigma_m_s: float = Field(gt=0, default=0.1, description="vertical velocity (the bob)")
    gait_turn_rate_rad_s: float = Field(gt=0, default=0.5, description="a turn: the pace is not learned")
    gait_turn_hold_s: float = Field(ge=0, default=1.0, description="... from it, and this long after")


class Config(_Strict):
    topics: Topics = Topics()
    imu_profile: ImuProfile
    lidar_profile: LidarProfile
    mounting: Mounting = Mounting()
    head: HeadModel = HeadModel()
    smoother: SmootherSettings = SmootherSettings()
    paper: PaperSettings = PaperSettings()
    steps: StepSettings = StepSettings()
    walking: WalkingSettings = WalkingSettings()
    online: OnlineSettings = OnlineSettings()
    devices: Devices = Devices()
    imu_calibration: ImuCalibration = ImuCalibration()
    source: str = Field(default="", description="the file it was loaded from")


def read_yaml(path: Path, what: str = "config file") -> dict[str, Any]:
    """A YAML mapping (empty for an empty file); every failure is a ConfigError naming it."""
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


PROFILE_KEYS = ("imu_profile", "lidar_profile")


def _resolve_profiles(layer: dict[str, Any], below: dict[str, Any], path: Path) -> dict[str, Any]:
    """Profiles named by file (configs/sensors/<name>.yaml) become mappings; a mapping
    with ``base: <name>`` starts from that file; a plain mapping refines the layer below."""
    out = dict(layer)
    for key in PROFILE_KEYS:
        value = layer.get(key)
        if value is None:
            continue
        if isinstance(value, str):
            out[key] = read_yaml(CONFIG_DIR / "sensors" / f"{value}.yaml")
        elif isinstance(value, dict):
            value = dict(value)
            base = value.pop("base", None)
            start = read_yaml(CONFIG_DIR / "sensors" / f"{base}.yaml") if base else below.get(key, {})
            out[key] = _merge(start, value)
        else:
            raise ConfigError(f"{path}: {key} must be a profile name or a mapping")
    return out


def explain(exc: ValidationError, path: Path) -> str:
    """A validation failure as one line: the file, then each key and what is wrong."""
    parts = []
    for err in exc.errors():
        key = ".".join(str(p) for p in err["loc"])
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        parts.append(f"{key}: {msg}")
    return f"{path}: " + "; ".join(parts)


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Config:
    """The default config, with the file at ``path`` and then ``overrides`` laid over it."""
    data = _resolve_profiles(read_yaml(DEFAULT_CONFIG), {}, DEFAULT_CONFIG)
    src = DEFAULT_CONFIG
    layers: list[tuple[dict[str, Any], Path]] = []
    if path is not None:
        src = Path(path)
        layers.append((read_yaml(src), src))
    if overrides:
        layers.append((overrides, src))
    for layer, where in layers:
        layer = _resolve_profiles(layer, data, where)
        data = {**_merge(data, layer), **{k: layer[k] for k in PROFILE_KEYS if k in layer}}
    data["source"] = str(src)
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(explain(exc, src)) from None


def update_config_file(path: str | Path, key: str, values: dict[str, Any]) -> None:
    """Set the top-level mapping ``key`` of the YAML file at ``path`` (created if missing)
    to ``values``, keeping the rest of the file and its comments."""
    from ruamel.yaml import YAML

    path = Path(path)
    rt = YAML()
    try:
        doc = rt.load(path.read_text()) if path.exists() else None
    except Exception as exc:  # ruamel's parser errors share no base class worth naming
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    doc[key] = values
    try:
        with path.open("w") as fh:
            rt.dump(doc, fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write ({exc.strerror})") from None
