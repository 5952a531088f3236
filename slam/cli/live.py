"""`hulidar live --source bag:WALK [--rate 1.0|max] --out OUT`: the online mode.

Runs the incremental smoother as the samples come (a recording replayed with its own
timing, or the helmet's sensors with ``--source device:CONFIG``), with a status line on
the terminal; at the end, or at Ctrl-C, writes the same files as `process` with the
online figures in report.json.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from types import FrameType
from typing import Any

import click

from slam.config import load_config
from slam.errors import InputError
from slam.online.session import LiveSession, Status
from slam.online.sources import parse_source
from slam.outputs import write_outputs


def _rate(value: str) -> float | None:
    if value == "max":
        return None
    try:
        rate = float(value)
    except ValueError:
        raise InputError(f"--rate {value!r}: a positive number or 'max'") from None
    if rate <= 0:
        raise InputError(f"--rate {value!r}: a positive number or 'max'")
    return rate


def _show(status: Status) -> None:
    line = (
        f"\rt {status.t:8.1f} s  x{status.rate:5.1f} real time  update {status.update_ms:6.2f} ms  "
        f"map {status.points:8d} points  steps {status.steps:3d}"
    )
    sys.stderr.write(line)
    sys.stderr.flush()


def run_live(
    source_spec: str, out: Path, config_file: Path | None, rate: str = "1.0", status: bool = False
) -> dict[str, Any]:
    started = time.perf_counter()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: a file is there; give a folder (it is made if missing)")
    config = load_config(config_file)
    out.mkdir(parents=True, exist_ok=True)  # what must last to the end is spooled there
    source = parse_source(source_spec, config, _rate(rate), spool_dir=out)
    if config_file is None and source_spec.startswith("device:"):
        from slam.online.device import DeviceSource

        assert isinstance(source, DeviceSource)
        config = source.config  # the helmet's config is the run's too (its sensor profiles)
    session = LiveSession(source, config, status=_show if status else None, spool_dir=out)

    def stop(signum: int, frame: FrameType | None) -> None:
        session.stop_requested = True
        source.close()

    previous = signal.signal(signal.SIGINT, stop)
    try:
        session.run()
    finally:
        signal.signal(signal.SIGINT, previous)
    if status:
        sys.stderr.write("\n")
    result = session.result()
    walk = source.seen(session.t_last)
    extra = {"config": config.source, "source_spec": source_spec, "rate": rate}
    return write_outputs(out, walk, result, extra, started=started)


@click.command()
@click.option(
    "--source",
    "source_spec",
    required=True,
    help="bag:PATH, a recording (any that `process` reads), replayed; or device:CONFIG, the "
    "helmet's sensors as CONFIG's devices: section names them (CONFIG is then the run's "
    "config too, unless --config is given)",
)
@click.option(
    "--rate",
    default="1.0",
    show_default=True,
    help="replay speed of a bag: a factor of its own timing, or 'max' (as fast as it is "
    "processed); a device runs at its own pace",
)
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="output folder: map.ply, trajectory.tum, steps.csv, report.json (as `process`), "
    "written at the end or at Ctrl-C; the map is kept there while it grows",
)
@click.option("--config", "config_file", type=click.Path(path_type=Path), help="YAML laid over the defaults")
@click.option(
    "--quiet",
    is_flag=True,
    help="no status line (on stderr: sample time reached, speed against real time, mean "
    "update time, map points, step warnings)",
)
def command(source_spec: str, rate: str, out: Path, config_file: Path | None, quiet: bool) -> None:
    """Map and warn of steps while the samples arrive: the incremental smoother on a
    recording replayed or on the helmet's sensors. Ctrl-C stops it and still writes
    every output; report.json has the online figures (realtime factor, update times,
    step-warning latency)."""
    report = run_live(source_spec, out, config_file, rate, status=not quiet)
    online = report["online"]
    u = online["update_ms"]
    alerts = online["step_alert_latency_s"]
    state = "interrupted, " if online["interrupted"] else ""
    click.echo(
        f"{state}{report['duration_s']:.1f} s of data at x{online['realtime_factor']:.1f} real time; "
        f"update mean {u['mean']:.2f} ms, p95 {u['p95']:.2f} ms; {report['counts']['points']} map points; "
        f"{alerts['n']} step warnings; wrote {out}"
    )
