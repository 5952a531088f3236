"""The typed config: defaults, profiles by name and inline, and errors naming key and file."""

from pathlib import Path

import pytest

from slam.config import ConfigError, load_config


def test_defaults_load_the_datasheet_profiles() -> None:
    cfg = load_config()
    assert cfg.imu_profile.name == "ICM-20948"
    assert cfg.imu_profile.gyro_noise_density == pytest.approx(0.015 * 3.141592653589793 / 180, rel=1e-3)
    assert cfg.lidar_profile.max_range == 40.0
    assert cfg.topics.imu == "/imu/data_raw"


def test_file_overrides_profile_fields_and_names(tmp_path: Path) -> None:
    path = tmp_path / "helmet.yaml"
    path.write_text(
        "imu_profile: {base: mpu9255, gyro_bias_initial: 0.01}\n"
        "lidar_profile: tfmini_plus\n"
        "smoother: {batch_keyframe_hz: 20}\n"
    )
    cfg = load_config(path)
    assert cfg.imu_profile.name == "MPU-9255"
    assert cfg.imu_profile.gyro_bias_initial == 0.01
    assert cfg.lidar_profile.name == "Benewake TFmini Plus"
    assert cfg.smoother.batch_keyframe_hz == 20
    assert cfg.smoother.max_iterations == load_config().smoother.max_iterations


def test_inline_refinement_keeps_the_profile_below() -> None:
    cfg = load_config(overrides={"imu_profile": {"gyro_bias_initial": 0.5}})
    assert cfg.imu_profile.name == "ICM-20948"
    assert cfg.imu_profile.gyro_bias_initial == 0.5


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("smoother: {keyframe_hzz: 3}\n", "smoother.keyframe_hzz: unknown key"),
        ("online: {keyframe_hz: -3}\n", "online.keyframe_hz: Input should be greater than 0"),
        ("online: {lag: 1.0}\n", "online.lag: unknown key"),
        ("mounting: {lidar_xyz: [1, 2]}\n", "mounting.lidar_xyz"),
        ("lidar_profile: no_such_lidar\n", "no_such_lidar.yaml: no such config file"),
        ("- a list\n", "expected a mapping"),
        ("smoother: {keyframe_hz: [\n", "not valid YAML"),
    ],
)
def test_bad_config_names_key_and_file(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    message = str(err.value)
    assert expected in message
    assert "bad.yaml" in message or "no_such_lidar" in message
