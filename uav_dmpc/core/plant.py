"""A vehicle's true motion: the plant the controllers fly, which is not their model.

The local MPCs plan with eq. (1), a perfect double integrator, and the paper's vehicles are
exactly that. A real vehicle is not: its actuators lag, wind pushes it, its odometry is
noisy. ``Vehicle`` is one UAV under ``config.PlantModel``; the in-process simulator and the
world node both step their vehicles through it, so a seeded run is the same in both.

- ideal: x(k+1) = A x(k) + B (u(k) + d(k)), eq. (1) with the disturbance d added.
- lag: the acceleration follows the command with a first-order lag, da/dt = (u - a) / tau,
  integrated exactly over dt with the command held (zero-order hold).
- d(k) = mean + g(k): g is an Ornstein-Uhlenbeck gust per axis (std, correlation time),
  discretised exactly: g(k+1) = g(k) e^(-dt/T) + std sqrt(1 - e^(-2 dt/T)) n, n ~ N(0, 1).
- odometry: the state plus white noise (position_std, velocity_std).

Each vehicle draws its gusts and its odometry noise from two streams seeded with
(plant.seed, uav_id): how many vehicles there are or in which order they step changes
nothing.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .config import PlantModel
from .model import INPUT_DIM, STATE_DIM, Dynamics, rollout


class Vehicle:
    def __init__(self, plant: PlantModel, uav_id: int, initial_state: ArrayLike, dt: float) -> None:
        self.plant = plant
        self.uav_id = uav_id
        self.dt = dt
        self.state = np.array(initial_state, dtype=float).reshape(STATE_DIM)
        self.acceleration = np.zeros(INPUT_DIM)    # what the actuators deliver (the lag model's state)
        self._motion = np.random.default_rng([plant.seed, uav_id, 0])
        self._sensing = np.random.default_rng([plant.seed, uav_id, 1])
        self.gust = plant.disturbance_std * self._motion.standard_normal(INPUT_DIM)   # stationary from the start
        self._mean = np.array(plant.disturbance_mean, dtype=float)
        self._lag = Dynamics(dt, plant.actuator_lag if plant.model == 'lag' else 0.0)

    @property
    def disturbance(self) -> np.ndarray:
        """d(k): the acceleration the controller does not know, m/s^2."""
        return self._mean + self.gust

    def step(self, command: ArrayLike) -> None:
        """Fly one dt under ``command`` (the agent's u*(0|k)), held over the step."""
        u = np.asarray(command, dtype=float).reshape(INPUT_DIM)
        d = self.disturbance
        if self.plant.model == 'lag':
            self._lagged_step(u, d)
        else:
            # with d = 0 this is bit for bit the agent's own x*(1|k): an exact plant changes no result
            self.state = rollout(self.state, (u + d)[None, :], self.dt)[1]
            self.acceleration = u
        self.next_gust()

    def _lagged_step(self, u: np.ndarray, d: np.ndarray) -> None:
        # the lag's one exact discretisation, the one mpc.model lag predicts with
        p, v, self.acceleration = self._lag.step(self.state[:3], self.state[3:], self.acceleration, u, d)
        self.state = np.concatenate([p, v])

    def next_gust(self) -> None:
        """d(k) -> d(k+1): the gust's next draw."""
        std = self.plant.disturbance_std
        if not std:
            return
        keep = math.exp(-self.dt / self.plant.correlation_time)
        self.gust = self.gust * keep + std * math.sqrt(1.0 - keep * keep) * self._motion.standard_normal(INPUT_DIM)

    def odometry(self) -> np.ndarray:
        """The state as the vehicle reports it: x(k) plus the odometry noise (one draw per call)."""
        return self.measure(self.state)

    def measure(self, state: np.ndarray) -> np.ndarray:
        """``state`` plus this vehicle's next draw of odometry noise."""
        if not (self.plant.position_std or self.plant.velocity_std):
            return np.array(state, dtype=float)     # no draw: the stream serves the noise alone
        noise = self._sensing.standard_normal(STATE_DIM)
        scale = np.repeat([self.plant.position_std, self.plant.velocity_std], 3)
        return state + scale * noise


class Fleet:
    """The tracking UAVs of a run (id -> x_i(0)) as core.plant's vehicles; core.quadrotor.Quadrotors for crazyflow.

    The simulator and the world node fly a fleet, which hides which vehicles it holds: one step
    flies them all, each on its command u*(0|k) and, where the vehicle tracks a setpoint
    (crazyflow), from its plan's x*(0|k).
    """

    def __init__(self, plant: PlantModel, initial: Mapping[int, ArrayLike], dt: float) -> None:
        self.vehicles = {i: Vehicle(plant, i, x, dt) for i, x in initial.items()}

    @property
    def state(self) -> dict[int, np.ndarray]:
        return {i: v.state for i, v in self.vehicles.items()}

    def step(self, commands: Mapping[int, ArrayLike], starts: Mapping[int, ArrayLike | None]) -> None:
        """Fly one dt: UAV i on ``commands[i]``; ``starts[i]`` (x*(0|k), or None) is for a tracking vehicle."""
        for i, vehicle in self.vehicles.items():
            vehicle.step(commands[i])

    def report(self, uav_id: int) -> tuple[np.ndarray, Attitude | None]:
        """What UAV ``uav_id`` reports now, with its attitude.

        [p, v] with plant.noise (one draw), v in the body frame; attitude None: level flight, v in world axes.
        """
        return self.vehicles[uav_id].odometry(), None

    def odometry(self, uav_id: int) -> np.ndarray:
        """x_i(k) as the agent reads the vehicle's report (read_report), one draw of noise."""
        return read_report(*self.report(uav_id))

    def attitude(self, uav_id: int) -> Attitude | None:
        """Level flight: these vehicles have no attitude."""
        return None


@dataclass(frozen=True)
class Attitude:
    """A vehicle's orientation (world from body, quaternion x, y, z, w) and body rates (rad/s, body frame)."""

    quaternion: tuple[float, float, float, float]
    body_rates: tuple[float, float, float]

    @property
    def rotation(self) -> np.ndarray:
        """The rotation matrix, world from body, of the (unit) quaternion."""
        x, y, z, w = self.quaternion
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    def to_body(self, v: ArrayLike) -> np.ndarray:
        return self.rotation.T @ np.asarray(v, dtype=float)

    def to_world(self, v_body: ArrayLike) -> np.ndarray:
        return self.rotation @ np.asarray(v_body, dtype=float)


def read_report(report: np.ndarray, attitude: Attitude | None) -> np.ndarray:
    """The state [p, v] of a vehicle's report [p, v_body]: the twist is in the body frame (nav_msgs/Odometry).

    None (a level vehicle): the body's axes are the world's and the report is x itself. The
    simulator and the agent nodes read a report through this one function, so they see the
    same numbers, to the bit.
    """
    if attitude is None:
        return report
    return np.concatenate([report[:3], attitude.to_world(report[3:6])])

