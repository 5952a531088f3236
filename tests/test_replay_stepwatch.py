"""tools/replay_stepwatch.py: the step watch fed again what a live session fed it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_a_walk_not_recorded_is_named_and_the_others_replayed(tmp_path: Path) -> None:
    """A walk simulated but never recorded (/work/rec10b's walk_ramp_8 in session 10: the
    replay died there with a traceback, and the rest of its table was lost) is named, and
    the replay goes on; it is not simulated either (minutes, for nothing to replay)."""
    (tmp_path / "walk_ramp_8" / "walk").mkdir(parents=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    walks = ["--scenarios", "walk_ramp,walk_steps", "--seeds", "8"]
    run = subprocess.run(
        [sys.executable, "tools/replay_stepwatch.py", "replay", "--work", str(tmp_path), *walks],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines() == [
        f"walk_ramp           8  not recorded: run record --work {tmp_path} first",
        f"walk_steps          8  not recorded: run record --work {tmp_path} first",
    ]
    assert not (tmp_path / "walk_steps_8").exists()
