"""The tracking UAVs as quadrotors: crazyflow's identified dynamics under the firmware's Mellinger controller.

plant.model crazyflow flies every tracking UAV of a run in one batched crazyflow ``Sim`` (JAX on
the CPU): the Crazyflie 2.x bodies (``cf2x_L250``, ``cf2x_P250``, ``cf2x_T350``, ``cf21B_500``)
with first-principles dynamics and rotor speeds, the Holybro X500 (``hb_x500``) with the
identified attitude model crazyflow has for it. The vehicle is the quadrotor and its firmware's
position controller; the agent is the offboard planner above it, as with Crazyswarm2's
``cmd_full_state``:

- each tick the vehicle's state setpoint is the flight from the plan's x*(0|k) under u*(0|k)
  (p, v and the feed-forward acceleration; at the end x*(1|k) for eq. (1) without d^), sampled at
  the controller's rate, so the position loop holds the vehicle to it between ticks;
- a tick without a new plan (a late agent, a lost one) continues the last setpoint under the
  command held (core.plant's rule for a held command), so the setpoint never jumps;
- plant.disturbance acts as a force m d on the body, plant.noise on the odometry, seeded per UAV
  as for core.plant's vehicles (the same streams: a run differs from the ideal plant's only by
  the vehicle);
- the record holds the true states; the odometry carries the true attitude and body rates.

The fleet is deterministic: the same configuration flies the same numbers in the simulator and in
the world node, whatever steps around it.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import warnings
from collections.abc import Iterator, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .config import QUADROTOR_CONTROL_RATE, QUADROTORS, PlantModel
from .errors import ConfigError
from .model import INPUT_DIM, STATE_DIM, step
from .plant import Attitude, Fleet, Vehicle

# the X500 has no first-principles parameters in crazyflow: its identified attitude model with rotor lag and drag
_DYNAMICS = {**{d: 'first_principles' for d in QUADROTORS if d.startswith('cf')}, 'hb_x500': 'so_rpy_rotor_drag'}
PHYSICS_RATE = 500     # Hz: crazyflow's default integration rate
CONTROL_RATE = QUADROTOR_CONTROL_RATE
SPIN_UP = 1.0          # s flown before tick 0 on the initial velocity, so that rotors and attitude start in trim
# JAX's compiled steps, reused by the next start (UAV_DMPC_JAX_CACHE moves it)
CACHE_DIR = os.environ.get('UAV_DMPC_JAX_CACHE', os.path.join(os.path.expanduser('~'), '.cache', 'uav_dmpc', 'jax'))


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Standard output and error silenced at the C level while crazyflow loads and builds its scene.

    MuJoCo, MJX and XLA print there: MJX that its optional GPU backend (warp) is missing, MuJoCo a
    warning about crazyflow's own scene spec, XLA a CPU-feature mismatch on every compiled step it
    loads from the cache (tuning flags, not instructions). None of it is the run's; an error
    still comes out as the exception it raises.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def _mujoco_warning(text: str) -> None:
    """MuJoCo's warnings (about crazyflow's scene spec, not the run) go nowhere."""


def _jax():   # type: ignore[no-untyped-def]
    """JAX in double precision with its compilation cache: a later start skips most of the JIT."""
    # XLA logs each cached step's load as an error (the CPU-feature note of _quiet), at every start
    os.environ.setdefault('TF_CPP_MIN_LOG_LEVEL', '3')
    import jax
    jax.config.update('jax_enable_x64', True)
    jax.config.update('jax_platforms', 'cpu')
    os.makedirs(CACHE_DIR, exist_ok=True)
    jax.config.update('jax_compilation_cache_dir', CACHE_DIR)
    jax.config.update('jax_persistent_cache_min_compile_time_secs', 0.5)
    return jax


class Quadrotors(Fleet):
    """The tracking UAVs ``initial`` (id -> x_i(0)) as crazyflow quadrotors of ``plant.drone``."""

    def __init__(self, plant: PlantModel, initial: Mapping[int, ArrayLike], dt: float) -> None:
        steps = dt * CONTROL_RATE    # an integer: config checks dynamics.dt
        try:
            with _quiet():
                jax = _jax()
                import mujoco
                # MuJoCo appends each warning to MUJOCO_LOG.TXT in the working directory: the user's, not ours
                mujoco.set_mju_user_warning(_mujoco_warning)
                import crazyflow.sim.functional as functional
                from crazyflow.sim import Sim
        except ImportError as exc:
            raise ConfigError('the configuration', 'plant.model',
                              f'crazyflow needs the crazyflow package, which does not import ({exc}); '
                              'make setup installs it') from None
        self._jnp = jax.numpy
        self.plant = plant
        self.dt = dt
        self.ids = tuple(sorted(initial))
        self._control_steps = round(steps)
        self._physics_per_control = PHYSICS_RATE // CONTROL_RATE
        with _quiet():
            self._sim = Sim(n_worlds=1, n_drones=len(self.ids), drone=plant.drone, dynamics=_DYNAMICS[plant.drone],
                            control='state', freq=PHYSICS_RATE, state_freq=CONTROL_RATE)
        self.mass = float(np.asarray(self._sim.data.params.mass).ravel()[0])
        self._tick = self._build_tick(jax, functional)
        # the gust and noise streams of core.plant's vehicles: the same draws, whatever the vehicle
        self._streams = {i: Vehicle(plant, i, initial[i], dt) for i in self.ids}
        x0 = np.array([np.asarray(initial[i], dtype=float).reshape(STATE_DIM) for i in self.ids])
        self._spin_up(x0)
        self._attitudes = self._read_attitudes()
        self._state = {i: x0[n].copy() for n, i in enumerate(self.ids)}
        # the setpoint's reference state at the next tick: where a held command continues from
        self._reference = {i: x0[n].copy() for n, i in enumerate(self.ids)}

    def _build_tick(self, jax, functional):   # type: ignore[no-untyped-def]
        """One tick as one compiled call: the force set, then each controller step's setpoint and physics.

        Twenty Python calls into JAX a tick (one per controller step) cost more than the physics.
        """
        step = self._sim.build_step_fn()
        physics = self._physics_per_control

        def tick(data, force, setpoints):   # type: ignore[no-untyped-def]
            data = data.replace(states=data.states.replace(force=force))

            def control_step(data, setpoint):   # type: ignore[no-untyped-def]
                return step(functional.state_control(data, setpoint), n_steps=physics), None
            data, _ = jax.lax.scan(control_step, data, setpoints)
            return data
        return jax.jit(tick)

    def _device(self, x: np.ndarray):   # type: ignore[no-untyped-def]
        """``x`` for JAX, copied.

        The host-to-device transfer is asynchronous (and may alias on the CPU): a numpy buffer written
        after it was handed over changes a step still to run, so none is ever reused.
        """
        return self._jnp.array(x, copy=True)

    @property
    def state(self) -> dict[int, np.ndarray]:
        return self._state

    def _spin_up(self, x0: np.ndarray) -> None:
        """Fly SPIN_UP s on the initial velocity into the initial state, then set it exactly."""
        start = x0.copy()
        start[:, :3] -= x0[:, 3:] * SPIN_UP
        self._set(start)
        ticks = max(1, round(SPIN_UP / self.dt))
        still = np.zeros((len(self.ids), INPUT_DIM))
        for _ in range(ticks):
            self._fly(start, still, still)
            start = start.copy()
            start[:, :3] += start[:, 3:] * self.dt
        self._set(x0)

    def _set(self, x: np.ndarray) -> None:
        states = self._sim.data.states
        self._sim.data = self._sim.data.replace(states=states.replace(
            pos=self._device(x[None, :, :3]), vel=self._device(x[None, :, 3:])))

    def _fly(self, start: np.ndarray, u: np.ndarray, d: np.ndarray) -> None:
        """One tick from ``start`` (x at t = 0) under the commands ``u``, the force m d on the bodies.

        The setpoint at each controller step is eq. (1)'s flight under u alone: p0 + v0 t + u t^2 / 2,
        v0 + u t, and u as the feed-forward. Not the plan's x*(1|k): with d^ (estimation.disturbance)
        that already holds the wind the plan expects, and a vehicle sent there would fight the wind
        its command was chosen to use, so d^ would never change what the vehicle does.
        """
        n = len(self.ids)
        t = (np.arange(self._control_steps) / CONTROL_RATE)[:, None, None]
        p0, v0 = start[None, :, :3], start[None, :, 3:]
        setpoints = np.zeros((self._control_steps, 1, n, 16))
        setpoints[..., 12] = 1.0                       # level yaw: the plan has none
        setpoints[:, 0, :, 0:3] = p0 + v0 * t + 0.5 * u[None] * t * t
        setpoints[:, 0, :, 3:6] = v0 + u[None] * t
        setpoints[:, 0, :, 6:9] = u[None]
        self._sim.data = self._tick(self._sim.data, self._device(self.mass * d[None]), self._device(setpoints))

    def step(self, commands: Mapping[int, ArrayLike], starts: Mapping[int, ArrayLike | None]) -> None:
        """Fly one dt: UAV i from its plan's x*(0|k) (``starts[i]``) under ``commands[i]``.

        ``starts[i]`` None (no new plan this tick): the setpoint continues from where the last one ended
        under the command held, so it does not jump.
        """
        n = len(self.ids)
        start, u, d = np.zeros((n, STATE_DIM)), np.zeros((n, INPUT_DIM)), np.zeros((n, INPUT_DIM))
        for row, i in enumerate(self.ids):
            x0 = starts.get(i)
            start[row] = self._reference[i] if x0 is None else np.asarray(x0, dtype=float).reshape(STATE_DIM)
            u[row] = np.asarray(commands[i], dtype=float).reshape(INPUT_DIM)
            d[row] = self._streams[i].disturbance
        self._fly(start, u, d)
        states = self._sim.data.states
        pos, vel = np.asarray(states.pos)[0], np.asarray(states.vel)[0]
        self._attitudes = self._read_attitudes()
        for row, i in enumerate(self.ids):
            self._state[i] = np.concatenate([pos[row], vel[row]])
            self._reference[i] = step(start[row], u[row], self.dt)     # where this tick's setpoint ends
            self._streams[i].next_gust()

    def _read_attitudes(self) -> dict[int, Attitude]:
        """Every UAV's orientation and body rates, read from the simulation once per tick."""
        states = self._sim.data.states
        quat, rates = np.asarray(states.quat)[0], np.asarray(states.ang_vel)[0]
        out = {}
        for row, i in enumerate(self.ids):
            q, w = quat[row], rates[row]
            norm = math.sqrt(float(q @ q))
            out[i] = Attitude((float(q[0] / norm), float(q[1] / norm), float(q[2] / norm), float(q[3] / norm)),
                              (float(w[0]), float(w[1]), float(w[2])))
        return out

    def attitude(self, uav_id: int) -> Attitude:
        """UAV ``uav_id``'s true orientation and body rates, now."""
        return self._attitudes[uav_id]

    def report(self, uav_id: int) -> tuple[np.ndarray, Attitude | None]:
        """UAV ``uav_id``'s state plus plant.noise (core.plant's stream for ``uav_id``), v in the body frame."""
        x = self._streams[uav_id].measure(self._state[uav_id])
        attitude = self.attitude(uav_id)
        return np.concatenate([x[:3], attitude.to_body(x[3:])]), attitude

