"""How fast the drivers' decoders run against their sensors' top rates (each must keep
up with 100 times it). Everything runs on bytes in memory: no device, no I/O.

    .venv/bin/python tools/bench_parsers.py [--seconds 1.0]

Prints, for each decoder, the samples per second it handles and that rate over the
sensor's top rate.
"""

from __future__ import annotations

import argparse
import struct
import time
from collections.abc import Callable

import numpy as np

from drivers import bmp180, bmp280, lidarlite, tfmini
from drivers.clock import FrameClock
from drivers.emulated.barometers import BMP180_EXAMPLE, BMP280_EXAMPLE
from drivers.emulated.tfmini_pty import encode_frames
from drivers.icm20948 import Icm20948
from drivers.inertial import decode_fifo, fifo_samples
from drivers.mpu9255 import Ak8963
from drivers.tfmini import TfFrameParser
from slam.walk import RangeStatus


def rate(work: Callable[[], int], seconds: float) -> float:
    """Samples per second of ``work`` (which returns how many it handled), best of 3."""
    best = 0.0
    for _ in range(3):
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 3:
            n += work()
        best = max(best, n / (time.perf_counter() - start))
    return best


def tf_stream(n: int, seed: int = 0) -> bytes:
    """n frames at 1000 Hz as a TFmini Plus sends them, 5 % with 1-12 garbage bytes before."""
    rng = np.random.default_rng(seed)
    frames = encode_frames(rng.integers(10, 1200, n), rng.integers(100, 3000, n))
    out = bytearray()
    for i in range(n):
        if rng.random() < 0.05:
            out += rng.integers(0, 256, int(rng.integers(1, 13)), dtype=np.uint8).tobytes()
        out += frames[9 * i : 9 * i + 9]
    return bytes(out)


class _Port:  # only for TfLidar's constructor: samples() is fed directly
    def read(self, n: int) -> bytes:
        return b""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    args = ap.parse_args()
    rows: list[tuple[str, float, float]] = []

    stream = tf_stream(10_000)
    lidar = tfmini.TfLidar(_Port(), "tfmini_plus", "bench")  # type: ignore[arg-type]
    for chunk in (18, 90, 900):  # 2, 10 (the driver's 10 ms batches at 1000 Hz) and 100 frames a read
        pieces = [stream[i : i + chunk] for i in range(0, len(stream), chunk)]

        def parse(pieces: list[bytes] = pieces) -> int:
            parser = TfFrameParser()
            n = 0
            for p in pieces:
                frames = parser.feed(p)
                n += len(lidar.samples(frames, 0, len(p))) if len(frames) else 0
            return n

        rows.append((f"TFmini frames to RangeSamples, {chunk}-byte reads", rate(parse, args.seconds), 1000.0))

    def lidarlite_decode() -> int:
        for d in range(1000):
            state = lidarlite.range_status("v3", d, lidarlite.HEALTH, 120, 5)
            lidarlite.RangeSample(d, d * 0.01 if state == RangeStatus.OK else float("nan"), state, d, 120)
        return 1000

    rows.append(("LIDAR-Lite reading to RangeSample", rate(lidarlite_decode, args.seconds), 1000.0))

    rng = np.random.default_rng(1)
    for per_burst in (2, 9):  # a read every 8 ms (the recorder's) at 375 Hz and at 1125 Hz

        def fifo_decode(n: int = per_burst) -> int:
            burst = rng.integers(-30000, 30000, n * 6).astype(">i2").tobytes()
            stamper = FrameClock(1e9 / 1125)
            period = round(n * 1e9 / 1125)
            for k in range(100):
                decoded = decode_fifo(burst, 1.2e-3, 2.66e-4)
                fifo_samples(decoded, stamper.stamps(k * period, n))
            return 100 * n

        name = f"ICM-20948 / MPU-9255 FIFO, {per_burst} samples a read"
        rows.append((name, rate(fifo_decode, args.seconds), 1125.0))

    blocks = [
        struct.pack("<B3hBB", 1, 120 + k % 2, -340, 560, 0, 0) for k in range(2)
    ]  # new values each read
    icm = Icm20948.__new__(Icm20948)  # only its decoder runs: no device behind it
    icm._last_mag = b""

    def ak09916_decode() -> int:
        for k in range(1000):
            icm.decode_mag(blocks[k % 2], k)
        return 1000

    rows.append(("AK09916 block to MagSample", rate(ak09916_decode, args.seconds), 100.0))

    ak = Ak8963.__new__(Ak8963)
    ak.to_imu = np.eye(3) * 1.5e-7
    hx = struct.pack("<3hB", 120, -340, 560, 0)

    def ak8963_decode() -> int:
        for k in range(1000):
            ak.decode(hx, k)
        return 1000

    rows.append(("AK8963 block to MagSample", rate(ak8963_decode, args.seconds), 100.0))

    def bmp280_decode() -> int:
        for k in range(1000):
            bmp280.compensate(BMP280_EXAMPLE, 519888 + k, 415148 + k)
        return 1000

    rows.append(("BMP280 integer compensation", rate(bmp280_decode, args.seconds), 166.0))

    def bmp180_decode() -> int:
        for k in range(1000):
            bmp180.compensate(BMP180_EXAMPLE, 27898 + k, 23843 + k, 0)
        return 1000

    rows.append(("BMP180 integer compensation", rate(bmp180_decode, args.seconds), 110.0))

    width = max(len(r[0]) for r in rows)
    print(f"{'decoder':<{width}}  {'samples/s':>11}  {'top rate':>8}  ratio")
    for name, got, top in rows:
        flag = "" if got >= 100 * top else "  < 100x"
        print(f"{name:<{width}}  {got:11,.0f}  {top:6.0f} Hz  {got / top:6.0f}x{flag}")


if __name__ == "__main__":
    main()
