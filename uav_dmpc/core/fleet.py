"""The vehicles of a run, whichever plant.model they are: core.plant's or crazyflow's quadrotors."""
from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .config import PlantModel
from .plan import Plan
from .plant import Fleet
from .quadrotor import Quadrotors


def fleet(plant: PlantModel, initial: Mapping[int, ArrayLike], dt: float) -> Fleet:
    """The tracking UAVs ``initial`` (id -> x_i(0)) under ``plant``: crazyflow's quadrotors, or core.plant's vehicles.

    core.quadrotor loads JAX and crazyflow only when a fleet of quadrotors is built.
    """
    if plant.model == 'crazyflow':
        return Quadrotors(plant, initial, dt)
    return Fleet(plant, initial, dt)


def separable(plant: PlantModel) -> bool:
    """Whether each vehicle flies alone (core.plant: its own streams), so a share of them may fly in any process.

    crazyflow steps its quadrotors together in one simulation.
    """
    return plant.model != 'crazyflow'


def read_odometry(vehicles: Fleet, flying: Iterable[int]) -> dict[int, np.ndarray]:
    """The odometry of those of ``vehicles`` whose UAV flies the tick (one draw of noise each)."""
    held = vehicles.state
    return {i: vehicles.odometry(i) for i in flying if i in held}


def fly_plans(vehicles: Fleet, plans: Mapping[int, Plan]) -> None:
    """Step (3) of Algorithm 1: each vehicle flies its plan's u*(0|k) (a quadrotor from x*(0|k)); without one, u = 0."""
    held = vehicles.state
    vehicles.step({i: plans[i].applied_input if i in plans else np.zeros(3) for i in held},
                  {i: plans[i].state if i in plans else None for i in held})
