"""Tracking UAV i over a run: its local MPC, its state, its previous plan and its fallbacks.

The ROS agent node and the in-process simulator both drive this class, so a
distributed run and a simulated one compute the same numbers from the same inputs.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .config import SwarmConfig
from .controller import LocalMPC, local_problem
from .model import INPUT_DIM, rollout, shifted_inputs
from .plan import FALLBACK, OK, Plan


class TrackingAgent:
    def __init__(self, cfg: SwarmConfig, uav_id: int, form: str = 'epigraph') -> None:
        self.cfg = cfg
        self.uav_id = uav_id
        self.form = form
        self.problem = local_problem(cfg, uav_id)
        self.mpc = LocalMPC(self.problem, form=form)
        self.state = cfg.uav(uav_id).initial_state.copy()
        self.previous: Plan | None = None
        self.fallback_count = 0
        self.obstacles = cfg.obstacles
        self.weight = cfg.obstacle_weight

    @property
    def neighbour_ids(self) -> tuple[int, ...]:
        return self.problem.neighbour_ids

    def drop_neighbour(self, j: int) -> None:
        """Fly on without neighbour j (lost): eq. (7) and (14f) over the remaining neighbours only.

        N_i changes, and with it the parameters of the local problem: its solver is built again.
        """
        remaining = tuple(n for n in self.neighbour_ids if n != j)
        self.problem = local_problem(self.cfg, self.uav_id, remaining)
        self.mpc = LocalMPC(self.problem, form=self.form)

    def add_neighbour(self, j: int) -> None:
        """Take neighbour j (of the graph's N_i) back after it was dropped: it rejoined."""
        nbrs = tuple(n for n in self.cfg.graph.neighbours(self.uav_id) if n in (*self.neighbour_ids, j))
        self.problem = local_problem(self.cfg, self.uav_id, nbrs)
        self.mpc = LocalMPC(self.problem, form=self.form)

    def _guess(self) -> np.ndarray:
        """Warm start: the previous optimal inputs shifted by one tick (zero input at k = 0)."""
        if self.previous is None:
            return np.zeros((self.problem.horizon, INPUT_DIM))
        return shifted_inputs(self.previous.inputs)

    def plan(self, tick: int, leader_states: np.ndarray, assumed: Mapping[int, np.ndarray],
             late_neighbours: Iterable[int] = (), late_count: int = 0) -> Plan:
        """Solve tick k from the leader's x_r(.|k) and the neighbours' x^_j(.|k) (a mapping j -> (Np+1, 6))."""
        neighbours = np.array([assumed[j] for j in self.neighbour_ids]).reshape(
            len(self.neighbour_ids), self.problem.horizon + 1, 6)
        guess = self._guess()
        sol = self.mpc.solve(self.state, leader_states, neighbours, self.obstacles, self.weight, guess)
        if sol.ok:
            inputs, status, cost = sol.inputs, OK, sol.cost
        else:
            # Never fly a failed solve: the shifted previous plan (eq. 8) keeps u within (14e).
            inputs, status = guess, FALLBACK
            self.fallback_count += 1
            cost = self.mpc.cost(self.state, inputs, leader_states, neighbours, self.obstacles, self.weight)
        plan = Plan(uav_id=self.uav_id, tick=tick, states=rollout(self.state, inputs, self.problem.dt),
                    inputs=inputs, status=status, solver_status=sol.status, solve_time=sol.solve_time,
                    cost=cost, iterations=sol.iterations, fallback_count=self.fallback_count,
                    late_neighbours=tuple(late_neighbours), late_count=late_count)
        self.previous = plan
        return plan

    def advance(self) -> None:
        """Apply u*(0|k): x_i(k+1) = A x_i(k) + B u*(0|k) (eq. 6) = x*(1|k)."""
        assert self.previous is not None, 'advance() before plan()'
        self.state = self.previous.states[1].copy()
