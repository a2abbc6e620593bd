"""What the tracked UAV 0 flies: the paper's constant velocity, a path, or a stop; commands that change it.

The paper's leader flies u = 0 (eq. 1) for the whole run. A mission gives it a path (waypoints
flown in order at ``leader.cruise_speed``), a stop (brake to the lowest speed of the band, hold
heading and height) and a resume. UAV 0 follows its guidance law under the same double integrator
and the same input bounds (14e) as every UAV, and its predicted horizon x_r(0..Np|k) is the law
rolled out from x_r(k), so the agents plan against where it will be. Without a command it is the
paper's leader exactly (u = 0). Pure: the leader node, the simulator and the tests share it.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from .model import INPUT_DIM, step
from .scene import FormationChange, Obstacle

CRUISE, PATH, STOPPED = 'cruise', 'path', 'stopped'
KINDS = ('path', 'stop', 'resume', 'formation', 'obstacles')
_HEIGHT_GAIN = 0.5   # 1/s: the climb rate asked per metre of height error (a first-order approach)
_TURN_SHARE = 0.5    # of U_max spent turning at cruise speed: the rest keeps the speed and the height
_BAND_SHARE = 0.8    # of the formation's turn limit: its outer slots keep a margin to the speed band to track in


@dataclass(frozen=True)
class Command:
    """A command to the swarm, applied from ``tick``.

    To UAV 0 a path (waypoints), a stop or a resume; to the tracking UAVs a formation or an obstacle set
    (core.scene).
    """

    tick: int
    kind: str                                      # one of KINDS
    waypoints: tuple[tuple[float, float, float], ...] = ()
    formation: FormationChange | None = None
    obstacles: tuple[Obstacle, ...] | None = None

    def describe(self) -> str:
        """One line of what it commands (events.csv's detail)."""
        if self.kind == 'path':
            return 'path ' + ' '.join(f'({x:g}, {y:g}, {z:g})' for x, y, z in self.waypoints)
        if self.formation is not None:
            f = self.formation
            shape = f'{f.shape} spacing {f.spacing:g} m' if f.shape else f'explicit offsets of {list(f.ids)}'
            return f'formation {shape}' + (', reassigned' if f.reassign else '')
        if self.obstacles is not None:
            return f'obstacles ({len(self.obstacles)}) ' + ' '.join(
                f'#{o.id} ({o.position[0]:g}, {o.position[1]:g}) r {o.radius:g}' +
                (f' v ({o.velocity[0]:g}, {o.velocity[1]:g})' if o.moving else '') for o in self.obstacles)
        return self.kind


def obstacle_data(o: Obstacle) -> dict[str, object] | list[float]:
    """An obstacle as a configuration lists it: [x, y] for the paper's kind, else a mapping."""
    if not o.moving and o.radius == 0.0:
        return [o.position[0], o.position[1]]
    return {'id': o.id, 'position': list(o.position), 'velocity': list(o.velocity), 'radius': o.radius}


def command_data(c: Command) -> dict[str, object]:
    """A command as a configuration's ``commands:`` entry holds it (parsed back by core.config)."""
    out: dict[str, object] = {'tick': c.tick, 'command': c.kind}
    if c.kind == 'path':
        out['path'] = [list(w) for w in c.waypoints]
    if c.formation is not None:
        f = c.formation
        out['formation'] = ({'shape': f.shape, 'spacing': f.spacing} if f.shape else
                            {'ids': list(f.ids), 'offsets': [list(o) for o in f.offsets]}) | {'reassign': f.reassign}
    if c.obstacles is not None:
        out['obstacles'] = [obstacle_data(o) for o in c.obstacles]
    return out


def command_problem(kind: str, waypoints: Sequence[Sequence[float]], height: tuple[float, float]) -> str | None:
    """Why a command may not be applied (one line), or None."""
    if kind not in KINDS:
        return f'a command is one of {", ".join(KINDS)}, got {kind!r}'
    if kind != 'path':
        return None
    if not waypoints:
        return 'a path needs at least one pose'
    for n, w in enumerate(waypoints):
        if len(w) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in w):
            return f'pose {n} of the path is not 3 finite numbers: {list(w)}'
        if not height[0] <= w[2] <= height[1]:
            return f'pose {n} of the path is at z = {w[2]:g} m, outside the height band [{height[0]:g}, {height[1]:g}]'
    return None


@dataclass(frozen=True)
class Guidance:
    """UAV 0's flight law: its speed band, input bounds, cruise speed and waypoint radius (cfg.limits, leader.*)."""

    dt: float
    speed: tuple[float, float]      # [V_min, V_max], eq. (2)
    inputs: tuple[float, float]     # [U_min, U_max], eq. (4), per axis
    cruise: float                   # leader.cruise_speed
    reach: float                    # leader.waypoint_radius
    formation_turn: float = math.inf   # rad/s: the turn that keeps every slot in the speed band (scene.turn_limit)

    @property
    def turn_rate(self) -> float:
        """rad/s: the fastest turn at cruise speed, no tighter than the formation allows.

        Within a share of the input bound (v omega <= U_max / 2) and of the formation's turn limit.
        """
        inputs = _TURN_SHARE * min(abs(self.inputs[0]), abs(self.inputs[1])) / max(self.cruise, 1e-9)
        return min(inputs, _BAND_SHARE * self.formation_turn)


@dataclass(frozen=True)
class Flight:
    """UAV 0's mode, path and progress: all its law needs besides the state."""

    mode: str = CRUISE
    velocity: tuple[float, float, float] | None = None   # cruise: the paper's constant velocity (None: as it flies)
    waypoints: tuple[tuple[float, float, float], ...] = ()
    target: int = 0                                        # the waypoint flown to
    resume_to: str = CRUISE                                # stopped: the mode a resume returns to
    hold: tuple[float, float, float] | None = None         # stopped: the heading (cos, sin) and the height held


def _heading(v: np.ndarray) -> np.ndarray:
    n = float(np.hypot(v[0], v[1]))
    return np.array([1.0, 0.0]) if n < 1e-9 else v[:2] / n


def law(g: Guidance, f: Flight, x: np.ndarray) -> tuple[np.ndarray, Flight]:
    """u(k) of UAV 0 at state x under flight f, and the flight after it (a waypoint reached moves on)."""
    if f.mode == CRUISE and f.velocity is None:
        return np.zeros(INPUT_DIM), f                    # the paper's leader: u = 0, eq. (1)
    p, v = x[:3], x[3:]
    if f.mode == STOPPED:
        assert f.hold is not None
        c, s, z = f.hold
        want = np.array([g.speed[0] * c, g.speed[0] * s, _HEIGHT_GAIN * (z - p[2])])
    elif f.mode == CRUISE:
        assert f.velocity is not None
        want = np.array(f.velocity, dtype=float)
    else:
        target = f.target
        while target < len(f.waypoints) - 1 and \
                np.hypot(*(np.array(f.waypoints[target][:2]) - p[:2])) <= g.reach:
            target += 1
        f = replace(f, target=target)
        w = np.array(f.waypoints[target], dtype=float)
        to = w[:2] - p[:2]
        heading = _heading(v)
        desired = math.atan2(to[1], to[0])
        now = math.atan2(heading[1], heading[0])
        turn = (desired - now + math.pi) % (2 * math.pi) - math.pi
        limit = g.turn_rate * g.dt
        angle = now + max(-limit, min(limit, turn))
        speed = g.cruise
        if target == len(f.waypoints) - 1 and g.speed[0] == 0.0:
            speed = min(g.cruise, float(np.hypot(*to)) / max(g.dt, 1e-9) * 0.5)   # V_min = 0: come to a hold
        want = np.array([speed * math.cos(angle), speed * math.sin(angle), _HEIGHT_GAIN * (w[2] - p[2])])
    return _bounded((want - v) / g.dt, g.inputs), f


def _bounded(a: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    """``a`` scaled down (its direction kept) until every axis is within (14e)'s bounds: a brake stays a brake."""
    scale = 1.0
    for x in a:
        if x > bounds[1] > 0:
            scale = min(scale, bounds[1] / x)
        elif x < bounds[0] < 0:
            scale = min(scale, bounds[0] / x)
    return a * scale


def start_flight(f: Flight, command: Command, x: np.ndarray) -> Flight:
    """The flight after ``command`` at state x."""
    if command.kind not in ('path', 'stop', 'resume'):
        return f                                   # a formation or obstacles: the tracking UAVs' (core.scene)
    if command.kind == 'path':
        return Flight(mode=PATH, waypoints=command.waypoints)
    if command.kind == 'stop':
        if f.mode == STOPPED:
            return f
        h = _heading(x[3:])
        # the paper's leader resumes its constant velocity: the one it flew when stopped
        velocity = f.velocity if f.velocity is not None or f.mode != CRUISE else \
            (float(x[3]), float(x[4]), float(x[5]))
        return Flight(mode=STOPPED, velocity=velocity, waypoints=f.waypoints, target=f.target, resume_to=f.mode,
                      hold=(float(h[0]), float(h[1]), float(x[2])))
    if f.mode != STOPPED:
        return f
    return Flight(mode=f.resume_to, velocity=f.velocity if f.resume_to == CRUISE else None,
                  waypoints=f.waypoints, target=f.target)


def rollout(g: Guidance, f: Flight, x: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """x(0..Np) and u(0..Np-1) of UAV 0 flying its law from x: its predicted horizon."""
    states = np.empty((horizon + 1, x.size))
    inputs = np.empty((horizon, INPUT_DIM))
    states[0] = x
    for n in range(horizon):
        inputs[n], f = law(g, f, states[n])
        states[n + 1] = step(states[n], inputs[n], g.dt)
    return states, inputs
