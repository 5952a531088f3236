"""Cleaning of raw sensor streams into a Walk, shared by every reader (bag, CSV).

Each change to the input is counted as a ``Repair`` in ``Walk.repairs``; no sample is
dropped silently:

- ``unsorted``: stamps that go backwards; the stream is sorted by stamp (stable).
- ``nonfinite``: IMU, magnetometer or pressure samples with NaN/inf values are dropped
  (a range's NaN/inf is not dropped: it is a REP-117 status and is kept as one).
- ``duplicate``: samples whose stamp repeats the previous one are dropped, the first
  kept (after non-finite ones are gone, so a good sample wins over a broken one).
- ``below_min_range`` / ``above_max_range``: finite ranges outside the sensor's
  ``[min_range, max_range]`` become ``TOO_CLOSE`` / ``NO_RETURN``, as REP-117 asks.
- ``gap``: intervals longer than ``GAP_FACTOR`` times the stream's median period;
  reported, not filled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.errors import InputError
from slam.walk import (
    F64,
    Calibration,
    ImuSamples,
    LidarSamples,
    MagSamples,
    PressureSamples,
    RangeStatus,
    Repair,
    Walk,
    ranges_for_bag,
    status_from_ranges,
)

I64 = NDArray[np.int64]

# A gap is an interval this many times longer than the median sample period: far above
# the jitter of a healthy stream (a sample or two late), well below a lost second.
GAP_FACTOR = 5.0


@dataclass(frozen=True)
class RawStream:
    """One sensor's samples as read, before cleaning: stamps in ns and value columns."""

    name: str  # the topic or file, for repairs and messages
    t_ns: I64
    values: tuple[NDArray, ...]

    def __len__(self) -> int:
        return len(self.t_ns)


def find_gaps(t: F64, factor: float = GAP_FACTOR) -> tuple[F64, F64]:
    """Gaps in sorted times ``t``: the time each one starts (s) and its length (s)."""
    if len(t) < 3:
        return np.empty(0), np.empty(0)
    dt = np.diff(t)
    period = float(np.median(dt))
    if period <= 0:
        return np.empty(0), np.empty(0)
    idx = np.flatnonzero(dt > factor * period)
    return t[idx].copy(), dt[idx].copy()


def gap_repair(name: str, t: F64, factor: float = GAP_FACTOR) -> Repair | None:
    starts, lengths = find_gaps(t, factor)
    if not len(starts):
        return None
    i = int(np.argmax(lengths))
    return Repair(name, "gap", len(starts), f"longest {lengths[i]:.3f} s at t={starts[i]:.3f} s")


def clean_stream(stream: RawStream, *, drop_nonfinite: bool) -> tuple[RawStream, list[Repair]]:
    """Sort by stamp, drop non-finite samples (when asked) and repeated stamps."""
    t, values = stream.t_ns, stream.values
    repairs: list[Repair] = []
    backwards = int(np.count_nonzero(np.diff(t) < 0))
    if backwards:
        order = np.argsort(t, kind="stable")
        t, values = t[order], tuple(v[order] for v in values)
        repairs.append(Repair(stream.name, "unsorted", backwards, "stamps went backwards; sorted"))
    if drop_nonfinite:
        bad = np.zeros(len(t), dtype=bool)
        for v in values:
            bad |= ~np.isfinite(v.reshape(len(t), -1)).all(axis=1)
        if bad.any():
            t, values = t[~bad], tuple(v[~bad] for v in values)
            repairs.append(Repair(stream.name, "nonfinite", int(bad.sum()), "NaN/inf samples dropped"))
    dup = np.concatenate([[False], np.diff(t) == 0])
    if dup.any():
        same = np.ones(int(dup.sum()), dtype=bool)
        prev = np.flatnonzero(dup) - 1
        for v in values:
            a, b = v[dup].reshape(len(same), -1), v[prev].reshape(len(same), -1)
            same &= ((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=1)
        detail = f"repeated stamps dropped, {int((~same).sum())} with other values"
        t, values = t[~dup], tuple(v[~dup] for v in values)
        repairs.append(Repair(stream.name, "duplicate", len(same), detail))
    return RawStream(stream.name, t, values), repairs


def range_status(
    name: str, ranges: F64, min_range: F64 | float, max_range: F64 | float
) -> tuple[F64, NDArray[np.uint8], list[Repair]]:
    """REP-117 statuses of ``ranges``; finite values outside the limits get the matching
    status (counted). Returns the ranges as their REP-117 floats, the statuses, repairs."""
    status = status_from_ranges(ranges)
    finite = status == RangeStatus.OK
    low = finite & (ranges < min_range)
    high = finite & (ranges > max_range)
    status[low] = RangeStatus.TOO_CLOSE
    status[high] = RangeStatus.NO_RETURN
    repairs = [
        Repair(name, kind, int(mask.sum()), detail)
        for kind, mask, detail in (
            ("below_min_range", low, "finite range below min_range -> too close (-inf)"),
            ("above_max_range", high, "finite range above max_range -> no return (+inf)"),
        )
        if mask.any()
    ]
    return ranges_for_bag(ranges, status), status, repairs


def build_walk(
    *,
    imu: RawStream,
    lidar: RawStream,
    calibration: Calibration,
    mag: RawStream | None = None,
    pressure: RawStream | None = None,
    source: str = "",
) -> Walk:
    """The Walk of raw streams: ``imu.values`` = (gyro (N,3), accel (N,3)), ``lidar.values``
    = (range, min_range, max_range) (per sample), ``mag`` = (field,), ``pressure`` =
    (pascal,). Time zero is the first IMU stamp."""
    repairs: list[Repair] = []
    imu, fixes = clean_stream(imu, drop_nonfinite=True)
    repairs += fixes
    lidar, fixes = clean_stream(lidar, drop_nonfinite=False)
    repairs += fixes
    for stream in (imu, lidar):
        if not len(stream):
            raise InputError(f"{source}: {stream.name}: no usable samples")
    ranges, status, fixes = range_status(lidar.name, *lidar.values)
    repairs += fixes
    t0_ns = int(imu.t_ns[0])

    def rel(t_ns: I64) -> F64:
        return (t_ns - t0_ns).astype(np.float64) * 1e-9

    optional: dict[str, MagSamples | PressureSamples | None] = {"mag": None, "pressure": None}
    named: list[tuple[str, F64]] = [(imu.name, rel(imu.t_ns)), (lidar.name, rel(lidar.t_ns))]
    for key, stream, kind in (("mag", mag, MagSamples), ("pressure", pressure, PressureSamples)):
        if stream is None or not len(stream):
            continue
        stream, fixes = clean_stream(stream, drop_nonfinite=True)
        repairs += fixes
        if len(stream):
            optional[key] = kind(rel(stream.t_ns), stream.values[0])
            named.append((stream.name, rel(stream.t_ns)))
    repairs += [r for name, t in named if (r := gap_repair(name, t)) is not None]
    return Walk(
        imu=ImuSamples(named[0][1], *imu.values),
        lidar=LidarSamples(named[1][1], ranges, status),
        calibration=calibration,
        mag=optional["mag"],  # type: ignore[arg-type]
        pressure=optional["pressure"],  # type: ignore[arg-type]
        t0_ns=t0_ns,
        source=source,
        repairs=tuple(repairs),
    )
