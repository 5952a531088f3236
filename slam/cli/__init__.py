"""The `hulidar` command. Each subcommand lives in its own module of this package."""

from __future__ import annotations

import importlib
import sys

import click

from slam.errors import HulidarError

# name -> module under slam.cli defining a click command called `command`; imported only
# when that subcommand runs, so `hulidar --help` stays fast.
COMMANDS = {
    "simulate": "simulate",
    "info": "info",
    "process": "process",
    "evaluate": "evaluate",
    "demo": "demo",
    "live": "live",
    "record": "record",
    "calibrate": "calibrate",
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        module = importlib.import_module(f"slam.cli.{COMMANDS[cmd_name]}")
        return module.command


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hulidar")
def cli() -> None:
    """hulidar: maps and steps from a helmet's single-beam lidar and IMU.

    Typical use: `hulidar simulate sweep_u --out sim`, then
    `hulidar process sim/walk --out out`, then `hulidar evaluate out --truth sim`.
    """


def main() -> None:
    try:
        rv = cli.main(standalone_mode=False)
        if isinstance(rv, int):
            sys.exit(rv)
    except click.exceptions.Abort:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except HulidarError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
