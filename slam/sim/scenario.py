"""A scenario: which plan, which motion, which sensors, what clutter (configs/scenarios/*.yaml).

The scenario's ``config`` block is laid over configs/default.yaml with
``slam.config.load_config`` (sensor profiles, mounting), so a scenario states only what
it changes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from slam.config import CONFIG_DIR, Config, ConfigError, explain, load_config, read_yaml
from slam.errors import InputError
from slam.floorplan import Box, FloorPlan, load_floorplan

SCENARIO_DIR = CONFIG_DIR / "scenarios"
PLAN_DIR = CONFIG_DIR / "plans"

Range = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SweepPhase(_Strict):
    """Standing head sweeps about the neck pivot: a random sequence of targets."""

    kind: Literal["sweep"] = "sweep"
    duration_s: float = Field(gt=0)
    axis: Literal["yaw", "pitch", "mixed"] = "mixed"
    yaw_amplitude_deg: Range = (50.0, 110.0)  # each sweep's excursion from the base heading
    elevation_deg: Range = (-45.0, 25.0)  # pitch sweeps: down below the middle, up above; up +
    pitch_yaw_deg: Range = (-60.0, 60.0)  # where the head points during a pitch sweep
    peak_speed_deg_s: Range = (40.0, 120.0)
    dwell_s: Range = (0.05, 0.6)
    pitch_fraction: float = Field(ge=0, le=1, default=0.3, description="share of pitch blocks (mixed)")
    wobble_deg: float = Field(ge=0, default=1.5, description="RMS of the off-axis wobble")


class WalkPhase(_Strict):
    """Walking along waypoints (plan frame) with head bob, sway and small head turns."""

    kind: Literal["walk"] = "walk"
    waypoints: list[tuple[float, float]] = Field(min_length=1)
    speed_m_s: float = Field(gt=0, default=1.1)
    stops: dict[int, float] = Field(default_factory=dict, description="waypoint index -> seconds")
    step_hz: float = Field(gt=0, default=1.9)
    bob_m: float = Field(ge=0, default=0.04, description="vertical head bob, peak to peak")
    sway_m: float = Field(ge=0, default=0.03, description="lateral sway, peak to peak")
    head_turn_deg: float = Field(ge=0, default=4.0, description="RMS of small head turns")
    yaw_gait_deg: float = Field(ge=0, default=2.0, description="head yaw at the stride frequency, amplitude")
    pitch_gait_deg: float = Field(
        ge=0, default=1.4, description="head pitch at the step frequency, amplitude"
    )
    pitch_down_deg: float = 12.0
    corner_s: float = Field(gt=0, default=0.5, description="time scale of turns, starts, stops")


class StillPhase(_Strict):
    """Standing with the head still (e.g. a long recording for the sensor statistics)."""

    kind: Literal["still"] = "still"
    duration_s: float = Field(gt=0)


class ReplayPhase(_Strict):
    """A real head's recorded trajectory drives the helmet (slam.sim.replay): resampled
    into the motion's curves, turned and moved to start where the previous phase ended."""

    kind: Literal["replay"] = "replay"
    recording: Literal["aria"] = "aria"  # aria_mps_sample/ of the real-data folder
    data: str | None = Field(default=None, description="the real-data folder; default HULIDAR_DATA")
    start_s: float = Field(ge=0, default=0.0, description="from this time of the recording")
    end_s: float | None = Field(default=None, gt=0, description="to this one; default its end")
    pitch_down_deg: float = Field(default=12.0, description="the helmet's IMU below the head's mean")
    ease_s: float = Field(gt=0, default=1.0, description="the recording's clock eases in and out")
    smooth_s: float = Field(ge=0, default=0.01, description="Gaussian smoothing before resampling")


Phase = Annotated[SweepPhase | WalkPhase | StillPhase | ReplayPhase, Field(discriminator="kind")]


class MotionSpec(_Strict):
    imu_height_m: float = Field(gt=0, default=1.70, description="IMU above the floor at the start")
    still_s: float = Field(ge=0, default=1.0)
    end_still_s: float = Field(ge=0, default=0.5)
    pivot_in_imu: tuple[float, float, float] | None = None  # default: config head.pivot_in_imu
    phases: list[Phase] = Field(min_length=1)


class ImuOptions(_Strict):
    gyro_bias_initial_dps: float | None = Field(default=None, ge=0, description="norm; else the profile")
    accel_bias_initial: float | None = Field(default=None, ge=0, description="m/s^2 norm; else profile")


class LidarOptions(_Strict):
    clock_offset_s: float = 0.0  # lidar stamps = true sample time + offset


class BoxSpec(_Strict):
    min: tuple[float, float, float]
    max: tuple[float, float, float]

    def box(self) -> Box:
        return Box.from_corners(self.min, self.max)


class StartSpec(_Strict):
    x: float
    y: float
    yaw_deg: float = 0.0


class Scenario(_Strict):
    name: str = ""
    description: str
    plan: str  # a name under configs/plans/ or a path
    start: StartSpec | None = None  # default: the plan's start
    seed: int = 0
    t0_s: int = 1_700_000_000
    config: dict[str, Any] = Field(default_factory=dict)
    imu: ImuOptions = ImuOptions()
    lidar: LidarOptions = LidarOptions()
    motion: MotionSpec
    clutter: list[BoxSpec] = Field(default_factory=list)
    source: str = ""

    def load_plan(self) -> FloorPlan:
        path = Path(self.plan)
        if not path.suffix:
            path = PLAN_DIR / f"{self.plan}.json"
        elif not path.is_absolute() and self.source:
            path = Path(self.source).parent / path
        return load_floorplan(path)

    def load_config(self) -> Config:
        return load_config(overrides=self.config or None)

    def boxes(self) -> list[Box]:
        return [b.box() for b in self.clutter]


def bundled_scenarios() -> dict[str, str]:
    """Name -> one-line description of every scenario under configs/scenarios/."""
    out = {}
    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        data = read_yaml(path, "scenario file")
        out[path.stem] = str(data.get("description", "")).strip().splitlines()[0]
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A bundled scenario by name, or a scenario YAML file."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = SCENARIO_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            known = ", ".join(bundled_scenarios())
            raise InputError(f"no scenario named {name_or_path!r} (bundled: {known})")
    data = read_yaml(path, "scenario file")
    data.setdefault("name", path.stem)
    data["source"] = str(path)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(explain(exc, path)) from None
