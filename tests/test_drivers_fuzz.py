"""The register decoders on any bytes a device could return: never an exception, and
the values stay within what the formats can express."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers import bmp180, bmp280, lidarlite
from drivers.icm20948 import Icm20948
from drivers.inertial import decode_fifo
from drivers.mpu9255 import Ak8963
from slam.walk import RangeStatus

words = st.integers(0, 0xFFFF)


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=24, max_size=24), st.integers(0, (1 << 20) - 1), st.integers(0, (1 << 20) - 1))
def test_bmp280_compensation_never_raises(calib: bytes, adc_t: int, adc_p: int) -> None:
    cal = bmp280.Bmp280Calibration.from_bytes(calib)
    temp, _, p = bmp280.compensate(cal, adc_t, adc_p)
    assert isinstance(temp, int) and isinstance(p, int)


eeprom_words = st.lists(words.filter(lambda w: w not in (0, 0xFFFF)), min_size=11, max_size=11)


@settings(max_examples=300, deadline=None)
@given(eeprom_words, words, st.integers(0, (1 << 19) - 1), st.integers(0, 3))
def test_bmp180_compensation_only_refuses_what_divides_by_zero(
    cal_words: list[int], ut: int, up_raw: int, oss: int
) -> None:
    """Bosch's algorithm divides by X1 + MD and by B4; nonsense EEPROMs can make either 0,
    and that (a ValueError the driver reports) is the only way it may fail."""
    cal = bmp180.Bmp180Calibration.from_bytes(b"".join(w.to_bytes(2, "big") for w in cal_words))
    up = up_raw & ((1 << (16 + oss)) - 1)
    try:
        temp, p = bmp180.compensate(cal, ut, up, oss)
    except ValueError as exc:
        assert str(exc) in ("X1 + MD = 0", "B4 = 0")
        return
    assert isinstance(temp, int) and isinstance(p, int)


@given(words, st.integers(0, 255), st.integers(0, 255), st.sampled_from(["v3", "v3hp"]))
def test_lidarlite_status_of_any_reading(d_cm: int, status: int, strength: int, version: str) -> None:
    state = lidarlite.range_status(version, d_cm, status, strength, 5)  # type: ignore[arg-type]
    assert isinstance(state, RangeStatus)
    if state == RangeStatus.OK:
        assert 5 <= d_cm < 0x8000


@given(st.integers(0, 42).flatmap(lambda n: st.binary(min_size=12 * n, max_size=12 * n)))
def test_fifo_bursts_of_any_content_decode(data: bytes) -> None:
    rows = decode_fifo(data, 1.2e-3, 2.66e-4)
    assert len(rows) == len(data) // 12
    assert all(abs(v) <= 32768 * 1.2e-3 for r in rows for v in r)


@given(st.binary(min_size=9, max_size=9))
def test_ak09916_blocks_of_any_content_decode(block: bytes) -> None:
    imu = Icm20948.__new__(Icm20948)
    imu._last_mag = b""
    mag = imu.decode_mag(block, 0)
    if mag is not None:
        assert all(math.isfinite(v) and abs(v) <= 32768 * 0.15e-6 for v in mag.field)


@given(st.binary(min_size=7, max_size=7), st.tuples(*(st.integers(0, 255) for _ in range(3))))
def test_ak8963_blocks_of_any_content_decode(block: bytes, asa: tuple[int, int, int]) -> None:
    import numpy as np

    from drivers.inertial import AK8963_TO_IMU, MAG_T_PER_LSB

    ak = Ak8963.__new__(Ak8963)
    ak.to_imu = AK8963_TO_IMU @ np.diag((np.array(asa) - 128.0) / 256.0 + 1.0) * MAG_T_PER_LSB
    mag = ak.decode(block, 0)
    assert mag is None or all(abs(v) <= 32768 * 0.15e-6 * 1.5 for v in mag.field)
    assert (mag is None) == bool(block[6] & 0x08)
