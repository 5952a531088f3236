"""A bundled scenario simulated and replayed through the live session, as the online
tests share it: the walk, its truth and the session after the run."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.config import Config, load_config
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.sim.run import SimResult, simulate
from slam.sim.scenario import load_scenario


def replayed(
    name: str, seed: int | None = None, config: Config | None = None, sample_clock: bool = False
) -> tuple[SimResult, LiveSession]:
    """Scenario ``name`` at ``seed`` (its bundled one by default), replayed as fast as
    possible; ``sample_clock``: latencies on the samples' clock, not the wall's."""
    sim = simulate(load_scenario(name), seed=seed)
    session = LiveSession(ReplaySource(sim.walk, None, sample_clock=sample_clock), config or load_config())
    session.run()
    return sim, session


def height_errors(sim: SimResult, session: LiveSession) -> NDArray[np.float64]:
    """The online head height's error against the truth at each trajectory sample, m."""
    traj = session.result().trajectory
    _, truth = sim.truth.at(traj.t)
    return np.abs(traj.position[:, 2] - truth[:, 2])
