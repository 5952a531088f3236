"""The smoother in a real building's geometry: sweeps in the Willow Garage office's plan."""

from __future__ import annotations

import numpy as np

from slam.floorplan import load_floorplan
from slam.sim.scenario import PLAN_DIR


def test_the_derived_plans_are_walls_of_a_building():
    for name, walls, metres in (("willow_office", 40, 120.0), ("intel_lab", 150, 350.0)):
        plan = load_floorplan(PLAN_DIR / f"{name}.json")
        length = np.hypot(*(plan.walls[:, 1] - plan.walls[:, 0]).T)
        assert len(plan.walls) > walls and length.sum() > metres and length.min() >= 0.3
        assert np.isfinite(plan.floor_z(np.array([plan.start[:2]]))).all()
