"""The TF-family frame parser, validity rules and commands."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drivers import tfmini
from drivers.tfmini import FRAME_LEN, TfFrameParser
from slam.walk import RangeStatus


def frame(dist: int, strength: int, temp: int = 2048 + 8 * 256) -> bytes:
    body = bytes([0x59, 0x59]) + dist.to_bytes(2, "little") + strength.to_bytes(2, "little")
    body += temp.to_bytes(2, "little")
    return body + bytes([sum(body) & 0xFF])


def parse_all(chunks: list[bytes]) -> tuple[list[tuple[int, int, int]], TfFrameParser]:
    parser = TfFrameParser()
    out: list[tuple[int, int, int]] = []
    for c in chunks:
        f = parser.feed(c)
        out += list(zip(f.distance, f.strength, f.temp_raw, strict=True))
    return out, parser


def split(data: bytes, cuts: list[int]) -> list[bytes]:
    edges = sorted({min(c, len(data)) for c in cuts} | {0, len(data)})
    return [data[a:b] for a, b in itertools.pairwise(edges)]


frames_st = st.lists(
    st.tuples(st.integers(0, 0xFFFF), st.integers(0, 0xFFFF), st.integers(0, 0xFFFF)), max_size=30
)


def test_known_frame_decodes_and_reports_temperature() -> None:
    # 1.23 m, strength 500, 25 degrees C (raw 8 * 281)
    f = TfFrameParser().feed(frame(123, 500, 8 * 281))
    assert (f.distance, f.strength, f.end) == ([123], [500], [9])
    assert tfmini.temperature_c(f.temp_raw[0]) == 25.0


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400), st.lists(st.integers(0, 400), max_size=20))
def test_parser_never_raises_and_chunking_does_not_matter(data: bytes, cuts: list[int]) -> None:
    whole, p1 = parse_all([data])
    pieces, p2 = parse_all(split(data, cuts))
    assert whole == pieces
    assert (p1.frames, p1.bad_checksum, p1.skipped_bytes) == (p2.frames, p2.bad_checksum, p2.skipped_bytes)
    assert p1.frames * FRAME_LEN + p1.skipped_bytes + len(p1._tail) == len(data)


@settings(max_examples=300, deadline=None)
@given(frames_st, st.data())
def test_every_frame_in_noise_without_headers_is_recovered(frames: list, data: st.DataObject) -> None:
    noise = st.binary(max_size=20).map(lambda b: b.replace(b"\x59", b"\x5a"))
    stream = b"".join(data.draw(noise) + frame(*f) for f in frames) + data.draw(noise)
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=15))
    got, _ = parse_all(split(stream, cuts))
    assert got == frames


def _spurious_start(stream: bytes, starts: set[int]) -> bool:
    """Whether a good frame could start outside the real ones (noise that forms a frame)."""
    a = np.frombuffer(stream, dtype=np.uint8)
    for p in range(len(a) - FRAME_LEN + 1):
        if p not in starts and a[p] == a[p + 1] == 0x59 and int(a[p : p + 8].sum()) & 0xFF == a[p + 8]:
            return True
    return False


@settings(max_examples=300, deadline=None)
@given(frames_st, st.data())
def test_every_frame_in_arbitrary_noise_is_recovered(frames: list, data: st.DataObject) -> None:
    """Noise of any bytes (headers, half frames, bad checksums): every real frame comes
    back unless the noise itself happens to form a good frame (1 in 256 per stray header
    pair), which no parser of this protocol can tell apart."""
    noise = st.one_of(
        st.binary(max_size=12),
        st.builds(
            lambda f, k: f[:k], st.builds(frame, st.integers(0, 99), st.integers(0, 99)), st.integers(0, 8)
        ),
        st.builds(
            lambda f: f[:-1] + bytes([(f[-1] + 1) & 0xFF]),
            st.builds(frame, st.integers(0, 999), st.integers(0, 999)),
        ),
    )
    stream, starts = b"", set()
    for f in frames:
        stream += data.draw(noise)
        starts.add(len(stream))
        stream += frame(*f)
    stream += data.draw(noise)
    assume(not _spurious_start(stream, starts))
    got, parser = parse_all(split(stream, data.draw(st.lists(st.integers(0, len(stream)), max_size=15))))
    assert got == frames
    assert parser.frames == len(frames)


def test_bad_checksums_are_counted_and_skipped() -> None:
    good, broken = frame(200, 300), bytearray(frame(201, 300))
    broken[-1] ^= 0xFF
    got, parser = parse_all([good + bytes(broken) + good])
    assert [g[0] for g in got] == [200, 200]
    assert parser.bad_checksum == 1 and parser.skipped_bytes == FRAME_LEN


def _rule(model: str, dist: list[int], strength: list[int]) -> list[RangeStatus]:
    return [tfmini.MODELS[model].status(d, g) for d, g in zip(dist, strength, strict=True)]


def test_plus_status_rules() -> None:
    assert _rule("tfmini_plus", [123, 0, 0, 5, 300], [500, 50, 0xFFFF, 800, 99]) == [
        RangeStatus.OK,
        RangeStatus.NO_RETURN,
        RangeStatus.INVALID,
        RangeStatus.TOO_CLOSE,
        RangeStatus.NO_RETURN,
    ]


def test_other_models_status_rules() -> None:
    # TFmini-S distances are int16: -1, -2, -4 flag weak, saturated, ambient-saturated
    assert _rule("tfmini_s", [0xFFFF, 0xFFFE, 0xFFFC, 250], [300] * 4) == [
        RangeStatus.NO_RETURN,
        RangeStatus.INVALID,
        RangeStatus.INVALID,
        RangeStatus.OK,
    ]
    luna = _rule("tf_luna", [100, 0, 100, 15], [500, 50, 40000, 500])
    assert luna == [RangeStatus.OK, RangeStatus.NO_RETURN, RangeStatus.INVALID, RangeStatus.TOO_CLOSE]
    assert _rule("tf02_pro", [4500, 1200], [30, 200]) == [RangeStatus.NO_RETURN, RangeStatus.OK]
    assert _rule("tfmini", [20, 1300, 500], [0, 0, 0]) == [
        RangeStatus.TOO_CLOSE,
        RangeStatus.NO_RETURN,
        RangeStatus.OK,
    ]


def test_samples_carry_si_ranges_and_raw_fields() -> None:
    lidar = tfmini.TfLidar(None, "tfmini_plus", "test")  # type: ignore[arg-type]
    chunk = frame(123, 500, 8 * 281) + frame(0, 40)
    got = lidar.samples(TfFrameParser().feed(chunk), 1_000_000_000, len(chunk))
    assert [s.status for s in got] == [RangeStatus.OK, RangeStatus.NO_RETURN]
    assert got[0].range_m == pytest.approx(1.23) and np.isnan(got[1].range_m)
    assert (got[0].raw_distance, got[0].strength, got[0].temperature_c) == (123, 500, 25.0)
    # the newest frame is dated to its first byte on the wire (9 bytes at 115200: 0.78 ms)
    assert got[1].t_ns == 1_000_000_000 - 781_250
    assert got[0].t_ns == got[1].t_ns - 10_000_000  # one 100 Hz period earlier


def test_commands_match_the_manual_bytes() -> None:
    assert tfmini.frame_rate_command(100) == bytes.fromhex("5A 06 03 64 00 C7")
    assert tfmini.frame_rate_command(1000) == bytes.fromhex("5A 06 03 E8 03 4E")
    assert tfmini.frame_rate_command(0) == bytes.fromhex("5A 06 03 00 00 63")
    assert tfmini.trigger_command() == bytes.fromhex("5A 04 04 62")
    assert tfmini.output_command(False) == bytes.fromhex("5A 05 07 00 66")
    assert tfmini.output_command(True) == bytes.fromhex("5A 05 07 01 67")
    assert tfmini.save_command() == bytes.fromhex("5A 04 11 6F")
    assert tfmini.format_cm_command() == bytes.fromhex("5A 05 05 01 65")
    assert tfmini.command(0x06, bytes.fromhex("00 C2 01 00")) == bytes.fromhex("5A 08 06 00 C2 01 00 2B")
