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

CRUISE, PATH, STOPPED = 'cruise', 'path', 'stopped'
_HEIGHT_GAIN = 0.5   # 1/s: the climb rate asked per metre of height error (a first-order approach)
_TURN_SHARE = 0.5    # of U_max spent turning at cruise speed: the rest keeps the speed and the height


@dataclass(frozen=True)
class Command:
    """A command to UAV 0, applied from ``tick``: a path (waypoints), a stop or a resume."""

    tick: int
    kind: str                                      # path | stop | resume
    waypoints: tuple[tuple[float, float, float], ...] = ()


def command_problem(kind: str, waypoints: Sequence[Sequence[float]], height: tuple[float, float]) -> str | None:
    """Why a command may not be applied (one line), or None."""
    if kind not in ('path', 'stop', 'resume'):
        return f'a command is path, stop or resume, got {kind!r}'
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

    @property
    def turn_rate(self) -> float:
        """rad/s: the fastest turn at cruise speed within a share of the input bound (v omega <= U_max / 2)."""
        return _TURN_SHARE * min(abs(self.inputs[0]), abs(self.inputs[1])) / max(self.cruise, 1e-9)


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
