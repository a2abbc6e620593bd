"""The swarm's cooperative capability metrics (Section 4, eqs. 15-24) of one snapshot.

A snapshot is the leader's state and the tracking UAVs' states at one tick. Every
function takes only the UAVs present in it (a real-time tick may miss some): their
neighbour sets are restricted to the present UAVs and averages run over them.
Conventions where the paper's formulas are undefined: a UAV with no (present)
neighbour contributes 1 to eqs. (19), (23) and (24) (nothing to be unequal with);
eq. (23) takes the cosine of a zero velocity as 1 against another zero one, else 0.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from .controller import InPlaceFunction
from .graph import Graph

if TYPE_CHECKING:   # config imports nothing of metrics; the import is for the annotations only
    from .config import Communication, Safety, SwarmConfig

States = Mapping[int, ArrayLike]   # uav_id -> a state, position or velocity of the UAVs present

_MIN_DISTANCE = 1e-9   # m; keeps eq. (20)'s SNR finite for co-located UAVs


@dataclass(frozen=True)
class MetricsValue:
    velocity_consistency: float        # E1,1, eq. (15)
    position_matching: float           # E1,2, eq. (17)
    communication_equilibrium: float   # E2, eq. (19)
    safety: float                      # E3, eq. (21)
    velocity_alignment_baseline: float # eq. (23)
    position_matching_baseline: float  # eq. (24)
    min_inter_uav_distance: float
    min_obstacle_distance: float
    num_uavs: int

    FIELDS: ClassVar[tuple[str, ...]] = (
              'velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety',
              'velocity_alignment_baseline', 'position_matching_baseline',
              'min_inter_uav_distance', 'min_obstacle_distance')


@dataclass(frozen=True)
class Links:
    """The present UAVs' directed links i -> j of the graph, as rows into their sorted ids.

    Every metric of a snapshot is a sum over these links, done in array operations: a 1000-UAV
    swarm is scored in milliseconds where a loop over neighbourhoods took half a second.
    """

    ids: tuple[int, ...]      # the present tracking UAVs, sorted
    src: np.ndarray           # row of i, sorted by i then j
    dst: np.ndarray           # row of j
    degree: np.ndarray        # per row: the present neighbours' count
    leader: np.ndarray        # per row: b_i

    @classmethod
    def of(cls, graph: Graph, ids: Sequence[int]) -> Links:
        ids = tuple(sorted(int(i) for i in ids))
        row = {uav: r for r, uav in enumerate(ids)}
        pairs = [(r, row[j]) for r, i in enumerate(ids) for j in graph.neighbours(i) if j in row]
        src = np.array([a for a, _ in pairs], dtype=np.intp)
        dst = np.array([b for _, b in pairs], dtype=np.intp)
        return cls(ids=ids, src=src, dst=dst, degree=np.bincount(src, minlength=len(ids)),
                   leader=np.array([graph.b(i) for i in ids]))

    def mean(self, per_link: np.ndarray) -> np.ndarray:
        """Per row: the mean of ``per_link`` over its present links (nan without one)."""
        total = np.bincount(self.src, weights=per_link, minlength=len(self.ids))
        with np.errstate(invalid='ignore', divide='ignore'):
            return total / self.degree

    def mean_over_neighbourhoods(self, per_row: np.ndarray) -> float:
        """1/M sum_i per_row(i), with 1 for a UAV without a present neighbour (see the module doc)."""
        return float(np.where(self.degree > 0, per_row, 1.0).mean())


def _rows(values: States, ids: Sequence[int], width: int) -> np.ndarray:
    return np.array([np.asarray(values[i], dtype=float)[:width] for i in ids], dtype=float).reshape(len(ids), width)


def _slots(offsets: Mapping[int, np.ndarray], ids: Sequence[int]) -> np.ndarray:
    """x_ir per row: [p_ir, 0] (or a turning slot's [p, v] of core.scene)."""
    out = np.zeros((len(ids), 6))
    for r, i in enumerate(ids):
        p = np.asarray(offsets[i], dtype=float).ravel()
        out[r, :p.size] = p
    return out


def error_rows(leader_state: np.ndarray, x: np.ndarray, slots: np.ndarray, links: Links) -> np.ndarray:
    """z_i(k) of eq. (7) per row, with the neighbours' actual states."""
    z = links.leader[:, None] * (x - leader_state - slots)
    s, d = links.src, links.dst
    np.add.at(z, s, x[s] - slots[s] - x[d] + slots[d])
    return z


def formation_errors(leader_state: ArrayLike, states: States, graph: Graph,
                     offsets: Mapping[int, np.ndarray]) -> dict[int, np.ndarray]:
    """z_i(k) of eq. (7) with the neighbours' actual states; a mapping i -> (6,)."""
    links = Links.of(graph, list(states))
    z = error_rows(np.asarray(leader_state, dtype=float), _rows(states, links.ids, 6), _slots(offsets, links.ids),
                   links)
    return dict(zip(links.ids, z, strict=True))


def _matching(z: np.ndarray) -> float:
    return float(np.exp(-np.sqrt((z ** 2).sum(axis=1))).mean())


def velocity_consistency(errors: Mapping[int, np.ndarray]) -> float:
    """E1,1 = 1/M sum_i exp(-||z_i,v||), eqs. (15), (16)."""
    return _matching(np.array([z[3:] for z in errors.values()]).reshape(-1, 3))


def position_matching(errors: Mapping[int, np.ndarray]) -> float:
    """E1,2 = 1/M sum_i exp(-||z_i,p||), eqs. (17), (18)."""
    return _matching(np.array([z[:3] for z in errors.values()]).reshape(-1, 3))


def equilibrium_rows(p: np.ndarray, links: Links, comm: Communication) -> float:
    """E2 = 1/M sum_i e_i,c / e_i,max, eqs. (19), (20), over the rows' positions."""
    gap = p[links.src] - p[links.dst]
    d = np.maximum(np.sqrt((gap ** 2).sum(axis=1)), _MIN_DISTANCE)
    # eq. (20): B_ij log2(1 + alpha_ij), alpha_ij = P h_ij^2 / sigma^2, h_ij^2 = rho / d^2, per link
    # log2 as ln / ln 2, as the kernel takes it (CasADi has no log2): both the same number
    caps = comm.bandwidth_hz * (np.log(1.0 + comm.snr_at_1m / (d * d)) / math.log(2.0))
    best = np.full(len(links.ids), -np.inf)
    np.maximum.at(best, links.src, caps)
    with np.errstate(invalid='ignore', divide='ignore'):
        return links.mean_over_neighbourhoods(links.mean(caps) / best)


def communication_equilibrium(positions: States, graph: Graph, comm: Communication) -> float:
    """E2 = 1/M sum_i e_i,c / e_i,max, eqs. (19), (20)."""
    links = Links.of(graph, list(positions))
    return equilibrium_rows(_rows(positions, links.ids, 3), links, comm)


def safety_scores(d: np.ndarray, safety: Safety) -> np.ndarray:
    """S_ih of eq. (22) at horizontal distances d (any shape)."""
    d_saf, d_det = safety.obstacle_distance, safety.detection_range
    d = np.asarray(d, dtype=float)
    return np.where(d <= d_saf, 0.0, np.where(d < 0.5 * (d_saf + d_det), 2.0 * (d - d_saf) / (d_det - d_saf), 1.0))


def safety_score(d: float, safety: Safety) -> float:
    """S_ih of eq. (22) at horizontal distance d."""
    return float(safety_scores(np.array(d), safety))


def obstacle_distances(positions: States, obstacles: ArrayLike) -> np.ndarray:
    """d_ih(k) for every present tracking UAV i and obstacle h, shape (M, No)."""
    return _obstacle_rows(_rows(positions, list(positions), 3), obstacles)


def _obstacle_rows(p: np.ndarray, obstacles: ArrayLike) -> np.ndarray:
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    if not len(obstacles) or not len(p):
        return np.zeros((len(p), 0))
    return np.linalg.norm(p[:, None, :2] - obstacles[None, :, :], axis=2)


def swarm_safety(positions: States, obstacles: ArrayLike, safety: Safety, radii: ArrayLike = 0.0) -> float:
    """E3 = min_{i,h} S_ih (eq. 21) at the distances to the obstacles' surfaces (``radii``); 1 without obstacles."""
    return _worst_safety(obstacle_distances(positions, obstacles) - np.asarray(radii, dtype=float), safety)


def _worst_safety(d: np.ndarray, safety: Safety) -> float:
    """E3 of eq. (21) at the surface distances d (M, No): 1 without obstacles."""
    return float(safety_scores(d, safety).min()) if d.size else 1.0


def alignment_rows(v: np.ndarray, links: Links) -> float:
    """Eq. (23) over the rows' velocities."""
    a, b = v[links.src], v[links.dst]
    na, nb = np.sqrt((a ** 2).sum(axis=1)), np.sqrt((b ** 2).sum(axis=1))
    both = (na > 0) & (nb > 0)
    with np.errstate(invalid='ignore', divide='ignore'):
        cos = np.where(both, (a * b).sum(axis=1) / (na * nb), np.where(na == nb, 1.0, 0.0))
    return links.mean_over_neighbourhoods(links.mean(cos))


def velocity_alignment_baseline(velocities: States, graph: Graph) -> float:
    """Eq. (23): mean over i of the mean cosine between v_i and its neighbours' v_j."""
    links = Links.of(graph, list(velocities))
    return alignment_rows(_rows(velocities, links.ids, 3), links)


def baseline_matching_rows(p: np.ndarray, slots: np.ndarray, links: Links) -> float:
    """Eq. (24) over the rows' positions and slot positions."""
    s, d = links.src, links.dst
    gap = p[s] - slots[s] - p[d] + slots[d]
    return links.mean_over_neighbourhoods(np.exp(-links.mean(np.sqrt((gap ** 2).sum(axis=1)))))


def position_matching_baseline(positions: States, graph: Graph, offsets: Mapping[int, np.ndarray]) -> float:
    """Eq. (24): mean over i of exp(-mean_j ||p_i - p_ir - p_j + p_jr||)."""
    links = Links.of(graph, list(positions))
    return baseline_matching_rows(_rows(positions, links.ids, 3), _slots(offsets, links.ids)[:, :3], links)


_KERNEL_LINKS = 256   # links up to which a swarm's snapshot is one CasADi call: 3-4x the array functions' speed,
                      # built in under 0.1 s; a 1000-UAV V (2000 links) took 1 s to build and scored no faster
_KERNEL_POINTS = 33   # the leader and up to 32 UAVs: their closest pair in the kernel too (528 pairs); beyond,
                      # the blocked array function (the number is the same: a minimum)
_BLOCK = 256   # rows of the pairwise distances at a time: memory O(M) per block, not O(M^2)


def min_pairwise_distance(points: ArrayLike) -> float:
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return math.inf
    best = math.inf
    for lo in range(0, len(pts) - 1, _BLOCK):
        block = pts[lo:lo + _BLOCK]
        rest = pts[lo + 1:]
        d2 = ((block[:, None, :] - rest[None, :, :]) ** 2).sum(axis=2)
        # only the pairs (a, b) with a < b: row r of the block is point lo + r, column c is point lo + 1 + c
        upper = np.arange(len(rest))[None, :] >= np.arange(len(block))[:, None]
        best = min(best, float(d2[upper].min()))
    return math.sqrt(best)


def _numpy_sum(terms: Sequence[ca.SX]) -> ca.SX:
    """sum(terms) added in the order of numpy's pairwise summation of a contiguous float64 array.

    So a mean taken in CasADi is numpy's ``mean`` to the bit: sequential below 8 terms, 8 partial
    sums up to 128, halves (multiples of 8) beyond.
    """
    n = len(terms)
    if n < 8:
        total = terms[0] if n else ca.SX(0)
        for t in terms[1:]:
            total = total + t
        return total
    if n <= 128:
        r = list(terms[:8])
        i = 8
        while i < n - n % 8:
            r = [r[j] + terms[i + j] for j in range(8)]
            i += 8
        total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for t in terms[i:]:
            total = total + t
        return total
    half = n // 2
    half -= half % 8
    return _numpy_sum(terms[:half]) + _numpy_sum(terms[half:])


def _squares(rows: ca.SX) -> ca.SX:
    """Per column of a 2- or 3-row matrix: its squares added in order (numpy's sum over a row)."""
    total = rows[0, :] * rows[0, :]
    for k in range(1, rows.size1()):
        total = total + rows[k, :] * rows[k, :]
    return total


def _norm(rows: ca.SX) -> ca.SX:
    return ca.sqrt(_squares(rows))


class _Kernel:
    """Every metric of a snapshot, for one set of present UAVs and obstacle count: one call.

    The same operations as the array functions above (error_rows, equilibrium_rows, alignment_rows,
    baseline_matching_rows, _worst_safety), in their order, built once as a CasADi Function; a
    snapshot of the paper's swarm took about 50 numpy calls. Arguments: x (M, 6), x_0 (6), the slots
    (M, 6), the obstacles' centres (No, 2) and radii (No); the result: E1,1, E1,2, E2, E3, eq. (23),
    eq. (24), the smallest obstacle distance, and for a small swarm (_KERNEL_POINTS) the closest pair.
    """

    def __init__(self, links: Links, n_obs: int, safety: Safety, comm: Communication) -> None:
        m = len(links.ids)
        x, leader, slots = ca.SX.sym('x', 6, m), ca.SX.sym('leader', 6), ca.SX.sym('slots', 6, m)
        obstacles, radii = ca.SX.sym('obstacles', 2, n_obs), ca.SX.sym('radii', n_obs)
        src, dst = [int(r) for r in links.src], [int(r) for r in links.dst]
        p, v = x[0:3, :], x[3:6, :]
        # eq. (7) as error_rows: b_i (x_i - x_0 - x_ir), then each link's term added in the links' order
        z = [float(links.leader[r]) * ((x[:, r] - leader) - slots[:, r]) for r in range(m)]
        for a, b in zip(src, dst, strict=True):
            z[a] = z[a] + (((x[:, a] - slots[:, a]) - x[:, b]) + slots[:, b])
        zm = ca.horzcat(*z) if m else ca.SX(6, 0)
        matching_v = ca.exp(-_norm(zm[3:6, :]))
        matching_p = ca.exp(-_norm(zm[0:3, :]))
        rows: list[list[int]] = [[] for _ in range(m)]
        for n, a in enumerate(src):
            rows[a].append(n)

        def per_row(per_link: ca.SX) -> list[ca.SX | None]:
            """Links.mean: each row's links added in order (bincount) over its degree; None without one."""
            out: list[ca.SX | None] = []
            for r in range(m):
                if not rows[r]:
                    out.append(None)
                    continue
                total = per_link[rows[r][0]]
                for n in rows[r][1:]:
                    total = total + per_link[n]
                out.append(total / float(len(rows[r])))
            return out

        def over_neighbourhoods(values: Sequence[ca.SX | None]) -> ca.SX:
            """Links.mean_over_neighbourhoods: 1 for a UAV without a present neighbour."""
            return _numpy_sum([ca.SX(1.0) if value is None else value for value in values]) / float(m)

        # eqs. (19), (20)
        d = ca.fmax(_norm(p[:, src] - p[:, dst]), _MIN_DISTANCE) if src else ca.SX(1, 0)
        caps = comm.bandwidth_hz * (ca.log(1.0 + comm.snr_at_1m / (d * d)) / math.log(2.0))
        means = per_row(caps)
        equilibrium: list[ca.SX | None] = [
            None if mean is None else mean / ca.mmax(ca.vertcat(*[caps[n] for n in rows[r]]))
            for r, mean in enumerate(means)]
        # eq. (23)
        va, vb = v[:, src], v[:, dst]
        na, nb = _norm(va), _norm(vb)
        dot = (va[0, :] * vb[0, :] + va[1, :] * vb[1, :]) + va[2, :] * vb[2, :]
        cos = ca.if_else((na > 0) * (nb > 0), dot / (na * nb), ca.if_else(na == nb, 1.0, 0.0)) if src else ca.SX(1, 0)
        # eq. (24)
        gap = ((p[:, src] - slots[0:3, src]) - p[:, dst]) + slots[0:3, dst]
        baseline: list[ca.SX | None] = [None if mean is None else ca.exp(-mean)
                                        for mean in per_row(_norm(gap) if src else ca.SX(1, 0))]
        # eqs. (21), (22) at the distances to the obstacles' surfaces
        if n_obs:
            d_obs = ca.vertcat(*[_norm(p[0:2, :] - ca.repmat(obstacles[:, h], 1, m)) - radii[h] for h in range(n_obs)])
            d_saf, d_det = safety.obstacle_distance, safety.detection_range
            score = ca.if_else(d_obs <= d_saf, 0.0, ca.if_else(d_obs < 0.5 * (d_saf + d_det),
                                                               2.0 * (d_obs - d_saf) / (d_det - d_saf), 1.0))
            worst, closest = ca.mmin(score), ca.mmin(d_obs)
        else:
            worst, closest = ca.SX(1.0), ca.SX(math.inf)
        values = [_numpy_sum([matching_v[r] for r in range(m)]) / float(m),
                  _numpy_sum([matching_p[r] for r in range(m)]) / float(m),
                  over_neighbourhoods(equilibrium), worst, over_neighbourhoods(per_row(cos)),
                  over_neighbourhoods(baseline), closest]
        self.pairs = m + 1 <= _KERNEL_POINTS
        if self.pairs:      # min_pairwise_distance over the leader and the UAVs: a minimum is exact in any order
            points = ca.horzcat(leader[0:3], p)
            gaps = [points[:, a] - points[:, b] for a in range(m + 1) for b in range(a + 1, m + 1)]
            values.append(ca.sqrt(ca.mmin(_squares(ca.horzcat(*gaps)))) if gaps else ca.SX(math.inf))
        self._call = InPlaceFunction(ca.Function('metrics', [x, leader, slots, obstacles, radii],
                                                 [ca.densify(ca.vertcat(*values))]))

    def __call__(self, x: np.ndarray, leader: np.ndarray, slots: np.ndarray, obstacles: np.ndarray,
                 radii: np.ndarray) -> np.ndarray:
        return self._call(*(np.ravel(value) for value in (x, leader, slots, obstacles, radii)))[0]


class SwarmEvaluator:
    """All metrics of a snapshot for one swarm configuration."""

    def __init__(self, cfg: SwarmConfig, kernel: bool = True) -> None:
        """``kernel``: the whole swarm in one CasADi call where it can be (False: the array functions alone)."""
        self.graph = cfg.graph
        self.scene = cfg.scene()       # the formation and the obstacles as the commands left them
        self.safety = cfg.safety
        self.comm = cfg.communication
        # the whole swarm's snapshots are scored by one CasADi call (_Kernel), built here, before any tick:
        # a tick that misses a UAV (real time) or a swarm after a loss is scored by the array functions,
        # the same numbers, rather than stall on a build (14-30 ms for the paper's swarm, 87 ms for 100 UAVs)
        self._all = tuple(sorted(int(i) for i in cfg.ids))
        self._links = Links.of(self.graph, self._all)     # the present UAVs' links, built again when they change
        self._kernels: dict[int, _Kernel] | None = \
            {} if kernel and 0 < len(self._links.src) <= _KERNEL_LINKS else None
        self._kernel(self._links, len(self.scene.obstacles))

    def _kernel(self, links: Links, n_obs: int) -> _Kernel | None:
        """The whole swarm's kernel with this many obstacles (built the first time), or None."""
        if self._kernels is None or links.ids != self._all:
            return None
        kernel = self._kernels.get(n_obs)
        if kernel is None:      # a command that changes the obstacle count: once per count
            kernel = self._kernels[n_obs] = _Kernel(links, n_obs, self.safety, self.comm)
        return kernel

    def evaluate(self, leader_state: ArrayLike, states: States, tick: int = 0,
                 leader_states: ArrayLike | None = None) -> MetricsValue:
        """``states``: a mapping uav_id -> x_i(k) (6,) of the tracking UAVs present at tick k.

        The snapshot is scored against the formation and the obstacles in force at tick k (core.scene:
        the commands due by then are applied); ``leader_states``: UAV 0's horizon x_r(0..Np|k), whose
        turn moves the slots of a heading frame (without it the slots do not turn).
        """
        if not states:
            raise ValueError('a snapshot needs at least one tracking UAV')
        links = self._links
        if tuple(states) == links.ids:      # the same UAVs tick after tick, in order: their links built once
            ids = links.ids
        else:
            ids = tuple(sorted(int(i) for i in states))
            if links.ids != ids:
                links = self._links = Links.of(self.graph, ids)
        x = _rows(states, ids, 6)
        scene = self.scene
        scene.at(tick)
        leader = np.asarray(leader_state, dtype=float)
        horizon = np.asarray(leader if leader_states is None else leader_states, dtype=float).reshape(-1, 6)
        slots = scene.slots_now(ids, horizon)
        scene.settle(horizon[0])
        obstacles = scene.centres_now(tick)
        radii = scene.radii
        kernel = self._kernel(links, len(obstacles))
        pair: float | None = None
        if kernel is not None:
            out = kernel(x, leader, slots, obstacles, radii).tolist()
            e11, e12, e2, e3, alignment, baseline, closest = out[:7]
            pair = out[7] if kernel.pairs else None
        else:
            z = error_rows(leader, x, slots, links)
            p, d_obs = x[:, :3], _obstacle_rows(x[:, :3], obstacles) - radii
            e11, e12 = _matching(z[:, 3:]), _matching(z[:, :3])
            e2, e3 = equilibrium_rows(p, links, self.comm), _worst_safety(d_obs, self.safety)
            alignment, baseline = alignment_rows(x[:, 3:], links), baseline_matching_rows(p, slots[:, :3], links)
            closest = float(d_obs.min()) if d_obs.size else math.inf
        return MetricsValue(
            velocity_consistency=e11, position_matching=e12, communication_equilibrium=e2, safety=e3,
            velocity_alignment_baseline=alignment, position_matching_baseline=baseline,
            min_inter_uav_distance=(min_pairwise_distance(np.vstack([leader[:3], x[:, :3]])) if pair is None
                                    else pair),
            min_obstacle_distance=closest, num_uavs=len(ids))
