"""What a run will cost before it starts: memory and solver time from its size, against limits.

A configuration that would exhaust the machine (``mpc.horizon: 100000`` asks numpy for 1.3 TiB
of prediction matrices) is refused with the estimate and the limit before anything is allocated.
The estimates are upper-bound models of this implementation, not measurements of one run.
"""
from __future__ import annotations

from dataclasses import dataclass

FLOAT = 8                       # bytes
MAX_MEMORY = 8 * 2 ** 30        # bytes: a third of the 24 GiB development machine, room for ROS and the OS
MAX_SOLVE_HOURS = 48.0          # h of solver work for the whole run, on one core
SOLVE_AT_N5 = 0.5e-3            # s per solve at N_p = 5 (bench/solver_backends.py: median 0.48 ms)


@dataclass(frozen=True)
class Budget:
    per_tick_bytes: float        # the simulator keeps every tick's plans and rows
    per_uav_bytes: float         # each agent's prediction matrices and condensed QP
    per_solve_seconds: float

    @staticmethod
    def of(horizon: int, neighbours: int = 2, obstacles: int = 2, uavs: int = 1) -> Budget:
        n = horizon
        plan = ((n + 1) * 6 + n * 3) * FLOAT                       # one Plan: states and inputs
        rows = 14 * FLOAT * 3                                       # a trajectory row as Python objects
        prediction = (n + 1) * 6 * (n * 3 + 6) * FLOAT              # Phi, Gamma (model.prediction_matrices)
        qp = (n * (3 + obstacles)) ** 2 * FLOAT * 4                 # the condensed QP of each agent's SQP
        per_solve = SOLVE_AT_N5 * (n / 5) ** 3 * max(1.0, (neighbours + obstacles) / 4)
        return Budget((uavs + 1) * (plan + rows), prediction + qp, per_solve)


def budget_problems(uavs: int, horizon: int, ticks: int, neighbours: int = 2,
                    obstacles: int = 2) -> list[tuple[str, str]]:
    """(key, message) for every limit the run would exceed, the key naming what drives the cost."""
    b = Budget.of(horizon, neighbours, obstacles, uavs)
    size = f'({uavs} UAVs, horizon {horizon}, {ticks + 1} ticks)'
    by_ticks, by_uavs = (ticks + 1) * b.per_tick_bytes, uavs * b.per_uav_bytes
    out = []
    if by_ticks + by_uavs > MAX_MEMORY:
        key = 'run' if by_ticks > by_uavs else 'mpc.horizon' if b.per_uav_bytes > 2 ** 20 else 'uavs'
        out.append((key, f'the run would need about {(by_ticks + by_uavs) / 2 ** 30:.3g} GiB of memory {size}; '
                         f'the limit is {MAX_MEMORY / 2 ** 30:g} GiB'))
    hours = (ticks + 1) * uavs * b.per_solve_seconds / 3600
    if hours > MAX_SOLVE_HOURS:
        key = 'mpc.horizon' if b.per_solve_seconds > 10 * SOLVE_AT_N5 else 'run'
        out.append((key, f'the run would need about {hours:.3g} h of solver time {size}; '
                         f'the limit is {MAX_SOLVE_HOURS:g} h'))
    return out
