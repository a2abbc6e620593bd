"""The vehicles of a run, whichever plant.model they are: core.plant's or crazyflow's quadrotors."""
from __future__ import annotations

from collections.abc import Mapping

from numpy.typing import ArrayLike

from .config import PlantModel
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
