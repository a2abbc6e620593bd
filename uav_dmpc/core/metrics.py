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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import ArrayLike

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


def _present_neighbours(graph: Graph, uav: int, states: States) -> list[int]:
    return [j for j in graph.neighbours(uav) if j in states]


def _mean_over_neighbourhoods(values: States, graph: Graph, term: Callable[[int, list[int]], float]) -> float:
    """1/M sum_i term(i, N_i present), with 1 for a UAV without a present neighbour (see the module doc)."""
    return float(np.mean([term(i, nbrs) if (nbrs := _present_neighbours(graph, i, values)) else 1.0
                          for i in values]))


def formation_errors(leader_state: ArrayLike, states: States, graph: Graph,
                     offsets: Mapping[int, np.ndarray]) -> dict[int, np.ndarray]:
    """z_i(k) of eq. (7) with the neighbours' actual states; a mapping i -> (6,)."""
    leader_state = np.asarray(leader_state, dtype=float)
    out = {}
    def slot(i: int) -> np.ndarray:     # x_ir: [p_ir, 0] (or a turning slot's [p, v] of core.scene)
        p = np.asarray(offsets[i], dtype=float)
        return p if p.size == 6 else np.concatenate([p, np.zeros(3)])
    for i, x in states.items():
        x = np.asarray(x, dtype=float)
        x_ir = slot(i)
        z = graph.b(i) * (x - leader_state - x_ir)
        for j in _present_neighbours(graph, i, states):
            z = z + (x - x_ir - np.asarray(states[j], dtype=float) + slot(j))
        out[i] = z
    return out


def velocity_consistency(errors: Mapping[int, np.ndarray]) -> float:
    """E1,1 = 1/M sum_i exp(-||z_i,v||), eqs. (15), (16)."""
    return float(np.mean([math.exp(-np.linalg.norm(z[3:])) for z in errors.values()]))


def position_matching(errors: Mapping[int, np.ndarray]) -> float:
    """E1,2 = 1/M sum_i exp(-||z_i,p||), eqs. (17), (18)."""
    return float(np.mean([math.exp(-np.linalg.norm(z[:3])) for z in errors.values()]))


def channel_capacity(p_i: ArrayLike, p_j: ArrayLike, comm: Communication) -> float:
    """B_ij log2(1 + alpha_ij), alpha_ij = P h_ij^2 / sigma^2, h_ij^2 = rho / d^2 (eq. 20)."""
    d = max(float(np.linalg.norm(np.asarray(p_i) - np.asarray(p_j))), _MIN_DISTANCE)
    return comm.bandwidth_hz * math.log2(1.0 + comm.snr_at_1m / (d * d))


def communication_equilibrium(positions: States, graph: Graph, comm: Communication) -> float:
    """E2 = 1/M sum_i e_i,c / e_i,max, eqs. (19), (20)."""
    def ratio(i: int, nbrs: list[int]) -> float:
        caps = [channel_capacity(positions[i], positions[j], comm) for j in nbrs]
        return (sum(caps) / len(caps)) / max(caps)
    return _mean_over_neighbourhoods(positions, graph, ratio)


def safety_score(d: float, safety: Safety) -> float:
    """S_ih of eq. (22) at horizontal distance d."""
    d_saf, d_det = safety.obstacle_distance, safety.detection_range
    if d <= d_saf:
        return 0.0
    if d < 0.5 * (d_saf + d_det):
        return 2.0 * (d - d_saf) / (d_det - d_saf)
    return 1.0


def obstacle_distances(positions: States, obstacles: ArrayLike) -> np.ndarray:
    """d_ih(k) for every present tracking UAV i and obstacle h, shape (M, No)."""
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    if not len(obstacles) or not positions:
        return np.zeros((len(positions), 0))
    p = np.array([np.asarray(v)[:2] for v in positions.values()])
    return np.linalg.norm(p[:, None, :] - obstacles[None, :, :], axis=2)


def swarm_safety(positions: States, obstacles: ArrayLike, safety: Safety, radii: ArrayLike = 0.0) -> float:
    """E3 = min_{i,h} S_ih (eq. 21) at the distances to the obstacles' surfaces (``radii``); 1 without obstacles."""
    d = obstacle_distances(positions, obstacles) - np.asarray(radii, dtype=float)
    return min((safety_score(x, safety) for x in d.ravel()), default=1.0)


def velocity_alignment_baseline(velocities: States, graph: Graph) -> float:
    """Eq. (23): mean over i of the mean cosine between v_i and its neighbours' v_j."""
    def mean_cosine(i: int, nbrs: list[int]) -> float:
        cos = []
        for j in nbrs:
            a, b = np.asarray(velocities[i], dtype=float), np.asarray(velocities[j], dtype=float)
            na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
            cos.append(float(a @ b) / (na * nb) if na > 0 and nb > 0 else (1.0 if na == nb else 0.0))
        return sum(cos) / len(cos)
    return _mean_over_neighbourhoods(velocities, graph, mean_cosine)


def position_matching_baseline(positions: States, graph: Graph, offsets: Mapping[int, np.ndarray]) -> float:
    """Eq. (24): mean over i of exp(-mean_j ||p_i - p_ir - p_j + p_jr||)."""
    def matching(i: int, nbrs: list[int]) -> float:
        p = np.asarray(positions[i])
        dev = [np.linalg.norm(p - offsets[i] - np.asarray(positions[j]) + offsets[j]) for j in nbrs]
        return math.exp(-sum(dev) / len(dev))
    return _mean_over_neighbourhoods(positions, graph, matching)


def min_pairwise_distance(points: ArrayLike) -> float:
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return math.inf
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    return float(d[np.triu_indices(len(pts), 1)].min())


class SwarmEvaluator:
    """All metrics of a snapshot for one swarm configuration."""

    def __init__(self, cfg: SwarmConfig) -> None:
        self.graph = cfg.graph
        self.scene = cfg.scene()       # the formation and the obstacles as the commands left them
        self.safety = cfg.safety
        self.comm = cfg.communication

    def evaluate(self, leader_state: ArrayLike, states: States, tick: int = 0,
                 leader_states: ArrayLike | None = None) -> MetricsValue:
        """``states``: a mapping uav_id -> x_i(k) (6,) of the tracking UAVs present at tick k.

        The snapshot is scored against the formation and the obstacles in force at tick k (core.scene:
        the commands due by then are applied); ``leader_states``: UAV 0's horizon x_r(0..Np|k), whose
        turn moves the slots of a heading frame (without it the slots do not turn).
        """
        if not states:
            raise ValueError('a snapshot needs at least one tracking UAV')
        arrays = {i: np.asarray(x, dtype=float) for i, x in sorted(states.items())}
        positions = {i: x[:3] for i, x in arrays.items()}
        velocities = {i: x[3:] for i, x in arrays.items()}
        scene = self.scene
        scene.at(tick)
        horizon = np.asarray(leader_state if leader_states is None else leader_states, dtype=float).reshape(-1, 6)
        slots = {i: x[0] for i, x in scene.slots(list(arrays), horizon).items()}
        scene.settle(horizon[0])
        obstacles = scene.obstacle_positions(tick)[:, 0]
        errors = formation_errors(leader_state, arrays, self.graph, slots)
        d_obs = obstacle_distances(positions, obstacles) - scene.radii
        return MetricsValue(
            velocity_consistency=velocity_consistency(errors),
            position_matching=position_matching(errors),
            communication_equilibrium=communication_equilibrium(positions, self.graph, self.comm),
            safety=swarm_safety(positions, obstacles, self.safety, scene.radii),
            velocity_alignment_baseline=velocity_alignment_baseline(velocities, self.graph),
            position_matching_baseline=position_matching_baseline(positions, self.graph,
                                                                  {i: x[:3] for i, x in slots.items()}),
            min_inter_uav_distance=min_pairwise_distance([np.asarray(leader_state, dtype=float)[:3],
                                                          *positions.values()]),
            min_obstacle_distance=float(d_obs.min()) if d_obs.size else math.inf,
            num_uavs=len(arrays))
