"""What the tracking UAVs fly against besides UAV 0: the formation's offsets p_ir and the obstacles, tick by tick.

The configuration gives both at tick 0; commands change them from the tick they apply at, scripted
by tick in the configuration (``commands:``) or sent live (the leader node gives each its tick):
- ``formation``: new offsets, a generated shape (core.formation) or explicit ids and offsets; with
  ``reassign`` the slots go to the UAVs by a linear assignment that minimises the total travel from
  the current slots to the new ones. It uses the slots, not the UAVs' positions: every node knows
  the slots, so every node assigns alike (in formation, the UAVs fly at their slots).
- ``obstacles``: the whole current set, replacing the one before. An obstacle moves at constant
  velocity from the tick its set applied; constraint (9) predicts it so over the horizon, and its
  ``radius`` adds to d_o,saf (the distance that counts is to its surface).

``formation.frame: heading`` turns the offsets with UAV 0's heading along its predicted horizon (so
a V stays a V through a turn), and the slots move with the turn (their velocity is omega x p); a
UAV 0 flying along +x (the paper's leader) gives the world frame's offsets exactly. Pure: the
simulator and every node share it.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from . import formation

if TYPE_CHECKING:
    from .mission import Command

FRAMES = ('heading', 'world')
_PARKED = 1.0e6    # m: an unused obstacle slot of a local problem sits this far away (its eq. (9) term is 0)


@dataclass(frozen=True)
class Obstacle:
    """A vertical cylinder: its centre at the tick its set applied, its velocity and radius (0: the paper's)."""

    id: int
    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0

    @property
    def moving(self) -> bool:
        return self.velocity != (0.0, 0.0)


@dataclass(frozen=True)
class FormationChange:
    """New offsets: a shape with its spacing (core.formation), or explicit ids and offsets (shape '')."""

    shape: str = ''
    spacing: float = 0.0
    ids: tuple[int, ...] = ()
    offsets: tuple[tuple[float, float, float], ...] = ()
    reassign: bool = False


def _finite(values: Sequence[object]) -> bool:
    return all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in values)


def obstacles_problem(obstacles: Sequence[Obstacle]) -> str | None:
    """Why this obstacle set may not be applied (one line), or None."""
    seen: set[int] = set()
    for o in obstacles:
        if not _finite((*o.position, *o.velocity, o.radius)) or len(o.position) != 2 or len(o.velocity) != 2:
            return f'obstacle {o.id} is not finite numbers: position {list(o.position)}, velocity ' \
                   f'{list(o.velocity)}, radius {o.radius}'
        if o.radius < 0:
            return f'obstacle {o.id} has a negative radius ({o.radius:g} m)'
        if o.id in seen:
            return f'obstacle id {o.id} is given twice'
        seen.add(o.id)
    return None


def scene_problem(command: Command, ids: Sequence[int]) -> str | None:
    """Why a formation or obstacles command may not be flown by the UAVs ``ids`` (one line), or None."""
    if command.formation is not None:
        return formation_problem(command.formation, ids)
    return obstacles_problem(command.obstacles) if command.obstacles is not None else None


def formation_problem(change: FormationChange, ids: Sequence[int]) -> str | None:
    """Why this formation may not be flown by the UAVs ``ids`` (one line), or None."""
    if change.shape:
        if change.shape not in formation.SHAPES:
            return f'a formation shape is one of {", ".join(formation.SHAPES)} (or explicit offsets), ' \
                   f'got {change.shape!r}'
        if not _finite((change.spacing,)) or change.spacing <= 0:
            return f'a formation spacing must be a positive number of m, got {change.spacing!r}'
        if change.ids or change.offsets:
            return 'a formation is a shape or explicit ids and offsets, not both'
        return None
    if sorted(change.ids) != sorted(ids) or len(set(change.ids)) != len(change.ids):
        return f'the formation\'s ids {sorted(change.ids)} are not the run\'s UAVs {sorted(ids)}'
    if len(change.offsets) != len(change.ids):
        return f'{len(change.ids)} ids but {len(change.offsets)} offsets'
    for i, p in zip(change.ids, change.offsets, strict=True):
        if len(p) != 3 or not _finite(p):
            return f'the offset of UAV {i} is not 3 finite numbers: {list(p)}'
    return None


def new_offsets(current: Mapping[int, np.ndarray], change: FormationChange) -> dict[int, np.ndarray]:
    """p_ir of every UAV after ``change`` (checked by formation_problem), the slots reassigned if asked."""
    ids = sorted(current)
    if change.shape:
        slots = dict(zip(ids, formation.offsets(change.shape, len(ids), change.spacing), strict=True))
    else:
        slots = {i: np.array(p, dtype=float) for i, p in zip(change.ids, change.offsets, strict=True)}
    if not change.reassign:
        return slots
    old = np.array([current[i] for i in ids])
    new = np.array([slots[i] for i in ids])
    cost = np.linalg.norm(old[:, None, :] - new[None, :, :], axis=2)   # travel from UAV i's slot to slot j
    return {ids[r]: new[c].copy() for r, c in enumerate(assignment(cost))}


def assignment(cost: np.ndarray) -> list[int]:
    """The column of each row that minimises the total cost of a square matrix: the Hungarian method, O(n^3).

    Here, not scipy's: importing scipy.optimize costs every node ~0.35 s of CPU, all of them at the tick of
    a formation change on a shared machine. Ties go to the lower column (a stable answer on every node).
    """
    n = len(cost)
    u, v = np.zeros(n + 1), np.zeros(n + 1)   # the row and column potentials (1-based, 0 is a sentinel)
    match = [0] * (n + 1)                      # match[j]: the row given column j
    for row in range(1, n + 1):
        match[0], j0 = row, 0
        least = np.full(n + 1, np.inf)
        way = [0] * (n + 1)
        used = [False] * (n + 1)
        while match[j0]:
            used[j0] = True
            i0, delta, j1 = match[j0], np.inf, 0
            for j in range(1, n + 1):
                if used[j]:
                    continue
                reduced = cost[i0 - 1, j - 1] - u[i0] - v[j]
                if reduced < least[j]:
                    least[j], way[j] = reduced, j0
                if least[j] < delta:
                    delta, j1 = least[j], j
            for j in range(n + 1):
                if used[j]:
                    u[match[j]] += delta
                    v[j] -= delta
                else:
                    least[j] -= delta
            j0 = j1
        while j0:
            j1 = way[j0]
            match[j0] = match[j1]
            j0 = j1
    out = [0] * n
    for j in range(1, n + 1):
        out[match[j] - 1] = j - 1
    return out


def turn_limit(offsets: Sequence[np.ndarray], speed: float, band: tuple[float, float]) -> float:
    """rad/s: the fastest turn of UAV 0 at ``speed`` that keeps every slot's speed within the band.

    A slot at (x, y) in the heading frame flies v = (V - omega y, omega x) while UAV 0 turns at omega:
    |v|^2 = r^2 omega^2 - 2 V y omega + V^2 is kept within [V_min^2, V_max^2] for both turn directions.
    """
    limit = math.inf
    for p in offsets:
        x, y = float(p[0]), float(p[1])
        a, b = x * x + y * y, -2.0 * speed * y
        if a < 1e-12:
            continue
        for bound in band:
            disc = b * b - 4 * a * (speed * speed - bound * bound)
            if disc >= 0:     # the slot reaches this bound at these turn rates: the nearest one limits
                roots = ((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a))
                limit = min(limit, *(abs(r) for r in roots if abs(r) > 1e-9))
    return limit


_T = TypeVar('_T')


def _frozen(array: np.ndarray) -> np.ndarray:
    """``array`` made read-only: an answer the scene keeps and hands out again cannot be changed by a caller."""
    array.flags.writeable = False
    return array


# The turns computed lately, by UAV 0's horizon: a pure function's results, read-only arrays
_TURNS: dict[tuple[float, float, bytes], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
_TURNS_KEPT = 16


class Scene:
    """The offsets and obstacles in force, and the commands that change them at their ticks."""

    def __init__(self, offsets: Mapping[int, np.ndarray], obstacles: Sequence[Obstacle], dt: float,
                 frame: str = 'heading', commands: Sequence[Command] = ()) -> None:
        self.offsets = {int(i): np.asarray(p, dtype=float).copy() for i, p in offsets.items()}
        self.obstacles = tuple(obstacles)
        self.since = 0                     # the tick the obstacles' positions are of
        self.dt = dt
        self.frame = frame
        self.pending: list[Command] = sorted((c for c in commands if _is_scene(c)), key=_tick)
        self.heading = 0.0                 # rad: UAV 0's last heading, held while it hovers
        # an agent asks for the same slots and obstacles tick after tick (a leader at constant velocity,
        # fixed obstacles): the last answer of each is kept, keyed on all it depends on
        self._version = 0                  # counts the commands applied: offsets or obstacles changed
        self._moving = any(o.moving for o in self.obstacles)
        self._kept: dict[str, tuple[tuple[object, ...], object]] = {}   # per answer: (its key, its read-only arrays)

    def command(self, command: Command) -> None:
        """A formation or obstacles command (core.mission.Command), applied at its tick."""
        if _is_scene(command):
            self.pending.append(command)
            self.pending.sort(key=_tick)

    def at(self, tick: int) -> list[Command]:
        """Apply the commands due by ``tick``; the ones applied now."""
        now = []
        while self.pending and _tick(self.pending[0]) <= tick:
            c = self.pending.pop(0)
            if c.formation is not None:
                self.offsets = new_offsets(self.offsets, c.formation)
            if c.obstacles is not None:
                self.obstacles, self.since = tuple(c.obstacles), c.tick   # their centres are of its tick
                self._moving = any(o.moving for o in self.obstacles)
            self._version += 1
            now.append(c)
        return now

    @property
    def radii(self) -> np.ndarray:
        return np.array([o.radius for o in self.obstacles], dtype=float)

    def obstacle_positions(self, tick: int, horizon: int = 0) -> np.ndarray:
        """(No, horizon + 1, 2): each obstacle's centre at ticks k..k+horizon, at constant velocity."""
        out = np.empty((len(self.obstacles), horizon + 1, 2))
        for h, o in enumerate(self.obstacles):
            p, v = np.array(o.position, dtype=float), np.array(o.velocity, dtype=float)
            if not o.moving:
                out[h] = p                       # the paper's: exactly where the configuration put it
                continue
            steps = np.arange(tick - self.since, tick - self.since + horizon + 1, dtype=float)
            out[h] = p + steps[:, None] * self.dt * v
        return out

    def _keep(self, name: str, key: tuple[object, ...], make: Callable[[], _T]) -> _T:
        """The last answer ``name`` gave if it was for ``key``, else ``make()``'s, kept for the next ask.

        ``make`` returns read-only arrays, so an answer handed out again is the same numbers.
        """
        kept = self._kept.get(name)
        if kept is not None and kept[0] == key:
            return kept[1]      # type: ignore[return-value]  # stored by this name with this type below
        value = make()
        self._kept[name] = (key, value)
        return value

    def centres_now(self, tick: int) -> np.ndarray:
        """(No, 2): each obstacle's centre at tick k, row 0 of obstacle_positions (read-only; fixed ones kept)."""
        return self._keep('centres', (self._version, tick if self._moving else None),
                          lambda: _frozen(self.obstacle_positions(tick)[:, 0]))

    def parked(self, tick: int, horizon: int, slots: int) -> tuple[np.ndarray, np.ndarray]:
        """The obstacles as a local problem with ``slots`` obstacle slots takes them: (slots, Np + 1, 2), radii.

        Read-only arrays: fixed obstacles give the same ones at every tick.
        """
        def park() -> tuple[np.ndarray, np.ndarray]:
            pos = np.full((slots, horizon + 1, 2), _PARKED)
            radii = np.zeros(slots)
            n = min(slots, len(self.obstacles))
            pos[:n] = self.obstacle_positions(tick, horizon)[:n]
            radii[:n] = self.radii[:n]
            return _frozen(pos), _frozen(radii)
        return self._keep('parked', (self._version, tick if self._moving else None, horizon, slots), park)

    def headings(self, leader_states: np.ndarray) -> np.ndarray:
        """psi(0..Np): UAV 0's heading along its predicted horizon (0 in the world frame)."""
        n = len(leader_states)
        if self.frame == 'world':
            return np.zeros(n)
        out = np.empty(n)
        last = self.heading
        for l, x in enumerate(leader_states):
            if math.hypot(x[3], x[4]) > 1e-6:
                last = math.atan2(x[4], x[3])
            out[l] = last
        return out

    def slots(self, ids: Sequence[int], leader_states: np.ndarray) -> dict[int, np.ndarray]:
        """x_ir(0..Np) of each UAV: [R(psi) p_ir, omega x R(psi) p_ir], (Np + 1, 6), along UAV 0's horizon."""
        ids = list(ids)
        return dict(zip(ids, self._slot_rows(ids, leader_states), strict=True))

    def slots_now(self, ids: Sequence[int], leader_states: np.ndarray) -> np.ndarray:
        """(len(ids), 6): x_ir(0) of each UAV, row 0 of slots() (its turn rate needs UAV 0's step 1 alone).

        Read-only: the last answer is kept, keyed on all it depends on (the same at every tick of a leader
        at constant velocity).
        """
        states = np.asarray(leader_states, dtype=float).reshape(-1, 6)[:2]
        return self._keep('slots', (self._version, tuple(ids), self.frame, self.heading, states[:, 3:5].tobytes()),
                          lambda: _frozen(self._slot_rows(ids, states)[:, 0]))

    def _slot_rows(self, ids: Sequence[int], leader_states: np.ndarray) -> np.ndarray:
        """(len(ids), len(leader_states), 6): slots() of ``ids`` as one array, in either frame."""
        states = np.asarray(leader_states, dtype=float).reshape(-1, 6)
        p = np.array([self.offsets[i] for i in ids]).reshape(-1, 3)    # every UAV at once: one array op each
        out = np.zeros((len(ids), len(states), 6))
        if self.frame == 'world':
            out[:, :, :3] = p[:, None, :]
            return out
        c, s, omega = self._turn(states)
        out[:, :, 0] = x = c * p[:, 0:1] - s * p[:, 1:2]
        out[:, :, 1] = y = s * p[:, 0:1] + c * p[:, 1:2]
        out[:, :, 2] = p[:, 2:3]
        out[:, :, 3] = -omega * y
        out[:, :, 4] = omega * x
        return out

    def slot_and_neighbours(self, uav: int, neighbours: Sequence[int],
                            leader_states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_ir(0..Np) of UAV i and the sum of its neighbours' x_jr(0..Np), as slots() gives them (read-only).

        The slots turn with UAV 0's velocities alone, so a leader at constant velocity gives the same
        ones at every tick: the last answer is kept.
        """
        states = np.asarray(leader_states, dtype=float).reshape(-1, 6)

        def add_up() -> tuple[np.ndarray, np.ndarray]:
            out = self._slot_rows((uav, *neighbours), states)
            total = out[1:].sum(axis=0)     # as np.sum over slots(), j in order (0 with no neighbour)
            return _frozen(out[0]), _frozen(total)
        return self._keep('slot_sum', (self._version, uav, tuple(neighbours), self.frame, self.heading,
                                       states[:, 3:5].tobytes()), add_up)

    def _turn(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cosine and sine of psi and the turn rate omega along UAV 0's horizon (a heading frame)."""
        key = (self.heading, self.dt, states[:, 3:5].tobytes())     # psi and omega are of the velocities alone
        known = _TURNS.get(key)
        if known is not None:      # every agent of a tick turns by the same leader horizon (the paper's scheme)
            return known
        n = len(states)
        psi = self.headings(states)
        v = states[:, 3:5]
        acc = np.diff(v, axis=0) / self.dt if n > 1 else np.zeros((1, 2))
        acc = np.vstack([acc, acc[-1:]]) if n > 1 else acc
        speed2 = (v ** 2).sum(axis=1)
        omega = np.where(speed2 > 1e-12, (v[:, 0] * acc[:, 1] - v[:, 1] * acc[:, 0]) / np.maximum(speed2, 1e-12), 0.0)
        if len(_TURNS) >= _TURNS_KEPT:
            _TURNS.clear()
        turn = (_frozen(np.cos(psi)), _frozen(np.sin(psi)), _frozen(omega))
        _TURNS[key] = turn
        return turn

    def settle(self, leader_state: np.ndarray) -> None:
        """After a tick: remember UAV 0's heading, to hold while it hovers."""
        if self.frame != 'heading':
            return
        vx, vy = float(leader_state[3]), float(leader_state[4])     # Python floats: math on them is the cheaper
        if math.hypot(vx, vy) > 1e-6:
            self.heading = math.atan2(vy, vx)


def _is_scene(command: Command) -> bool:
    return command.formation is not None or command.obstacles is not None


def _tick(command: Command) -> int:
    return command.tick
