"""Tracking UAV i over a run: its local MPC, its state, its previous plan and its fallbacks.

The ROS agent node and the in-process simulator both drive this class, so a
distributed run and a simulated one compute the same numbers from the same inputs.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .config import SwarmConfig
from .controller import LocalMPC, SolverShare, Surroundings, local_problem
from .estimation import StateEstimator
from .model import INPUT_DIM, Dynamics, shifted_inputs, zero_input_prediction
from .plan import FALLBACK, OK, Plan
from .scheme import LeaderEstimate


class TrackingAgent:
    def __init__(self, cfg: SwarmConfig, uav_id: int, form: str = 'epigraph', share: SolverShare | None = None) -> None:
        """``share``: the solvers of the other agents of this run in this process (core.controller.SolverShare)."""
        self.cfg = cfg
        self.uav_id = uav_id
        self.form = form
        self.share = share
        self.problem = local_problem(cfg, uav_id)
        self.mpc = LocalMPC(self.problem, form=form, share=share)
        self.state = cfg.uav(uav_id).initial_state.copy()
        self.previous: Plan | None = None
        self.fallback_count = 0
        self.scene = cfg.scene()    # the offsets and obstacles in force, changed by commands at their ticks
        self.weight = cfg.obstacle_weight
        self.relay = cfg.scheme == 'relay'
        self.linked = cfg.graph.b(uav_id) > 0.0    # hears the leader itself (b_i = 1)
        self.leader_estimate = LeaderEstimate()   # relay scheme: the freshest leader state heard
        self.dynamics = Dynamics(cfg.dt, cfg.model.lag)
        # mpc.model lag: what the actuators deliver, the commands flown through the lag (at rest at first)
        self.acceleration = np.zeros(INPUT_DIM)
        self.estimator = StateEstimator(cfg.estimation, self.dynamics) if cfg.estimation.active else None

    @property
    def neighbour_ids(self) -> tuple[int, ...]:
        return self.problem.neighbour_ids

    def drop_neighbour(self, j: int) -> None:
        """Fly on without neighbour j (lost): eq. (7) and (14f) over the remaining neighbours only.

        N_i changes, and with it the parameters of the local problem: its solver is built again.
        """
        self.fly_with(n for n in self.neighbour_ids if n != j)

    def add_neighbour(self, j: int) -> None:
        """Take neighbour j (of the graph's N_i) back after it was dropped: it rejoined."""
        self.fly_with((*self.neighbour_ids, j))

    def fly_with(self, neighbours: Iterable[int]) -> None:
        """Fly with these of the graph's N_i (in the graph's order); the solver is built again."""
        neighbours = tuple(neighbours)
        if neighbours == self.neighbour_ids:     # as flown (already in the graph's order): most ticks
            return
        keep = set(neighbours)
        nbrs = tuple(n for n in self.cfg.graph.neighbours(self.uav_id) if n in keep)
        if nbrs != self.neighbour_ids:
            self.rebuild(nbrs, self.problem.n_obstacles)

    def rebuild(self, neighbours: tuple[int, ...], obstacles: int) -> None:
        """The local problem and its solver for these neighbours and this many obstacle slots."""
        self.problem = local_problem(self.cfg, self.uav_id, neighbours, obstacles)
        self.mpc = LocalMPC(self.problem, form=self.form, share=self.share)

    def surroundings(self, tick: int, reference: np.ndarray) -> tuple[np.ndarray, Surroundings]:
        """The scene at tick k as the local problem takes it: the obstacles along the horizon, the slots, radii.

        A set with more obstacles than the problem has slots builds it again with as many; fewer park the
        spare slots out of range (their eq. (9) term is 0).
        """
        self.scene.at(tick)
        if len(self.scene.obstacles) > self.problem.n_obstacles:
            self.rebuild(self.neighbour_ids, len(self.scene.obstacles))
        n = self.problem.horizon
        obstacles, radii = self.scene.parked(tick, n, self.problem.n_obstacles)
        slot, total = self.scene.slot_and_neighbours(self.uav_id, self.neighbour_ids, reference)
        self.scene.settle(np.asarray(reference, dtype=float).reshape(-1, 6)[0])
        return obstacles, Surroundings(slot, total, radii)

    def _guess(self) -> np.ndarray:
        """Warm start: the previous optimal inputs shifted by one tick (zero input at k = 0)."""
        if self.previous is None:
            return np.zeros((self.problem.horizon, INPUT_DIM))
        return shifted_inputs(self.previous.inputs)

    def reference(self, tick: int, leader_states: np.ndarray, heard: Iterable[LeaderEstimate] = ()) -> np.ndarray:
        """The leader trajectory of eq. (7) for tick k: x_r(.|k), or under relay (core.scheme) the relayed estimate.

        ``heard``: the leader estimates carried by the neighbours' plans this tick is solved from.
        """
        if not self.relay:
            return leader_states
        if self.linked:
            self.leader_estimate = LeaderEstimate(tick, np.array(leader_states[0], dtype=float))
            return leader_states
        for estimate in heard:
            self.leader_estimate = self.leader_estimate.fresher(estimate)
        n = self.problem.horizon
        if self.leader_estimate.known:
            return self.leader_estimate.prediction(tick, n, self.problem.dt)
        # no estimate yet: the relayed term holds the UAV to its own zero-input prediction (damping only)
        return zero_input_prediction(self.state, n, self.problem.dt) - np.concatenate([self.problem.offset,
                                                                                      np.zeros(3)])

    def plan(self, tick: int, leader_states: np.ndarray, assumed: Mapping[int, np.ndarray],
             late_neighbours: Iterable[int] = (), late_count: int = 0,
             heard: Iterable[LeaderEstimate] = (), budget: float | None = None) -> Plan:
        """Solve tick k from the leader's x_r(.|k) and the neighbours' x^_j(.|k) (a mapping j -> (Np+1, 6)).

        ``budget``: the solve's wall-time budget in s (real time), or None (LocalMPC.solve).
        """
        neighbours = np.array([assumed[j] for j in self.neighbour_ids]).reshape(
            len(self.neighbour_ids), self.problem.horizon + 1, 6)
        leader_states = self.reference(tick, leader_states, heard)
        obstacles, around = self.surroundings(tick, leader_states)
        guess = self._guess()
        acceleration, disturbance = self.acceleration, self.disturbance
        sol = self.mpc.solve(self.state, leader_states, neighbours, obstacles, self.weight, guess, budget,
                             acceleration, disturbance, around)
        if sol.ok:
            inputs, status, cost = sol.inputs, OK, sol.cost
        else:
            # Never fly a failed solve: the shifted previous plan (eq. 8) keeps u within (14e).
            inputs, status = guess, FALLBACK
            self.fallback_count += 1
            cost = self.mpc.cost(self.state, inputs, leader_states, neighbours, obstacles, self.weight,
                                 acceleration, disturbance, around)
        plan = Plan(uav_id=self.uav_id, tick=tick, states=self._rollout(inputs),
                    inputs=inputs, status=status, solver_status=sol.status, solve_time=sol.solve_time,
                    cost=cost, iterations=sol.iterations, fallback_count=self.fallback_count,
                    late_neighbours=tuple(late_neighbours), late_count=late_count,
                    leader_estimate=self.leader_estimate, slack=sol.slack,
                    disturbance=(0.0, 0.0, 0.0) if disturbance is None else
                    (float(disturbance[0]), float(disturbance[1]), float(disturbance[2])))
        self.previous = plan
        return plan

    @property
    def disturbance(self) -> np.ndarray | None:
        """d^ the prediction flies with (estimation.disturbance), None without."""
        if self.estimator is None or not self.cfg.estimation.disturbance:
            return None
        return self.estimator.disturbance

    def fly(self, x: np.ndarray, seconds: float) -> np.ndarray:
        """``x`` flown ``seconds`` on (or back) under the command flying now, with the prediction model.

        What an odometry report between ticks is moved to the tick with (core.odometry): eq. (1)
        under u*(0|k-1), or behind the actuators' lag and with d^ where the agent has them.
        """
        command = self.previous.applied_input if self.previous is not None else np.zeros(INPUT_DIM)
        d = self.disturbance
        p, v, _ = Dynamics(seconds, self.dynamics.lag).step(
            x[:3], x[3:], self.acceleration, command, np.zeros(INPUT_DIM) if d is None else d)
        return np.concatenate([p, v])

    def _rollout(self, inputs: np.ndarray) -> np.ndarray:
        """x(0..Np|k) under ``inputs`` with the prediction model (eq. 14b, or core.model.Dynamics)."""
        return self.dynamics.rollout(self.state, inputs, self.acceleration, self.disturbance)

    def observe(self, state: np.ndarray) -> None:
        """x_i(k) from the vehicle's odometry, in place of the prediction x*(1|k-1) that advance() left.

        With estimation.filter kalman the agent plans from the filtered state; the disturbance
        estimate (estimation.disturbance) is corrected with every odometry either way.
        """
        z = np.array(state, dtype=float)
        if self.estimator is not None:
            self.estimator.update(z)
            if self.cfg.estimation.filter == 'kalman':
                z = self.estimator.state
        self.state = z

    def resume(self, plan: Plan) -> None:
        """Go on from ``plan``, this UAV's last published one (a respawned agent): at x*(1|k), warm."""
        if plan.uav_id != self.uav_id or plan.states.shape != (self.problem.horizon + 1, 6) or \
                plan.inputs.shape != (self.problem.horizon, INPUT_DIM):
            raise ValueError(f'not a plan of UAV {self.uav_id} with horizon {self.problem.horizon}')
        self.previous = plan
        self.fallback_count = plan.fallback_count
        self.leader_estimate = plan.leader_estimate
        self.state = plan.states[1].copy()

    def coast(self, tick: int) -> Plan:
        """Tick k flown without solving it: the shifted previous plan (eq. 8), as after a failed solve.

        For a tick already past on the clock (real time, the agent froze or fell behind): its
        solution would come too late to fly, and its vehicle flew its last plan meanwhile.
        """
        inputs = self._guess()
        plan = Plan(uav_id=self.uav_id, tick=tick, states=self._rollout(inputs),
                    inputs=inputs, status=FALLBACK, solver_status='skipped: behind the clock',
                    fallback_count=self.fallback_count, leader_estimate=self.leader_estimate)
        self.previous = plan
        return plan

    def advance(self) -> None:
        """Apply u*(0|k): x_i(k+1) = A x_i(k) + B u*(0|k) (eq. 6) = x*(1|k)."""
        assert self.previous is not None, 'advance() before plan()'
        self.state = self.previous.states[1].copy()
        command = self.previous.applied_input
        if self.estimator is not None:
            self.estimator.predict(command, self.acceleration)
            if self.cfg.estimation.filter == 'kalman' and self.estimator.started:
                self.state = self.estimator.state     # = x*(1|k), its model's own prediction
        self.acceleration = self.dynamics.acceleration_after(self.acceleration, command)
