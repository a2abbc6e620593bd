"""Where an agent-tick of the simulator goes, beside its solve (issue 20, item 1).

The ratio: ``--repeat`` in-process runs (``Simulator``, jobs 1) with only the NLP solver's calls
timed (one timer a call), and their median of everything else over the solve. The stages: one more
run with every stage of a tick timed: the NLP solver's calls (the solve: SQP or IPOPT), the other
CasADi functions of a solve (the start: parameter vector and warm start; the check of a solver's
answer; eq. (10) after a fallback), the Python that writes the start's arguments in place, the
Python around the solver in LocalMPC.solve, the scene (slots, obstacles along the horizon), the
relay reference, the plan built (rollout, Plan), eq. (8) assumptions and the exchange (NeighbourBook),
the metrics (SwarmEvaluator), the vehicles' step, the run record, and the simulator loop. Each stage's
time is its own (exclusive of the stages it calls), per agent-tick, with its ratio to the solve of
that run; the timers' own cost lands in the stages, so small ones look larger there than in the ratio.

    python bench/sim_breakdown.py [--config config/paper.yaml] [--ticks 150] [--repeat 3]
"""
from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core import agent, controller, fleet, metrics, neighbours, records, simulator, workers  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402

SOLVE = 'solve: the NLP solver calls'
TOTALS: dict[str, float] = defaultdict(float)
_STACK: list[list[float]] = []      # per open stage: [its start, the time of the stages it called]


def _enter() -> None:
    _STACK.append([time.perf_counter(), 0.0])


def _leave(label: str) -> None:
    start, inner = _STACK.pop()
    spent = time.perf_counter() - start
    TOTALS[label] += spent - inner
    if _STACK:
        _STACK[-1][1] += spent


def timed(label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        _enter()
        try:
            return fn(*args, **kwargs)
        finally:
            _leave(label)
    return wrapper


class TimedFunction:
    """A CasADi Function whose calls are one stage (``stats()`` and its other attributes passed through)."""

    def __init__(self, fn: Any, label: str) -> None:
        self.fn, self.label = fn, label

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        _enter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            _leave(self.label)

    def stats(self) -> Any:
        return self.fn.stats()

    def __getattr__(self, name: str) -> Any:
        # the rest of the wrapped InPlaceFunction (dense, memory, ...) read through
        return getattr(self.fn, name)


_PLAIN_INIT = controller.LocalMPC.__init__


def instrument(solve_only: bool = False) -> None:
    """Time the stages of a tick; ``solve_only``: the solver calls alone (one timer per call, ~0.5 us)."""
    init = _PLAIN_INIT

    def timed_init(self: controller.LocalMPC, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        for name in ('_solver', '_rescue', '_budget_rescue'):
            if getattr(self, name) is not None:
                setattr(self, name, TimedFunction(getattr(self, name), SOLVE))
        if solve_only:
            return
        for name in ('_start_slacks', '_slack_report', '_cost', '_prepare', '_report'):
            setattr(self, name, TimedFunction(getattr(self, name), 'other CasADi functions (start, check, eq. 10)'))
    controller.LocalMPC.__init__ = timed_init     # type: ignore[method-assign]
    if solve_only:
        return
    stages = (
        (controller.LocalMPC, 'parameters', 'parameter vector, warm start (Python)'),
        (controller.LocalMPC, 'prepare', 'parameter vector, warm start (Python)'),
        (controller.LocalMPC, 'slack', 'slack report (Python)'),
        (controller.LocalMPC, 'solve', 'LocalMPC.solve around the solver'),
        (controller.LocalMPC, '_call', 'LocalMPC.solve around the solver'),
        (controller.LocalMPC, '_run', 'LocalMPC.solve around the solver'),
        (agent.TrackingAgent, 'surroundings', 'scene (slots, obstacles)'),
        (agent.TrackingAgent, 'reference', 'relay reference'),
        (agent.TrackingAgent, 'plan', 'plan built (rollout, Plan)'),
        (agent.TrackingAgent, 'observe', 'agent: odometry, advance'),
        (agent.TrackingAgent, 'advance', 'agent: odometry, advance'),
        (agent.TrackingAgent, 'fly_with', 'agent: odometry, advance'),
        (neighbours.NeighbourBook, 'assumed', 'eq. (8) assumptions, exchange'),
        (neighbours.NeighbourBook, 'leader_estimate', 'eq. (8) assumptions, exchange'),
        (workers.Seat, 'exchange', 'eq. (8) assumptions, exchange'),
        (workers.Seat, 'receive', 'eq. (8) assumptions, exchange'),
        (workers.Seat, 'lose_neighbours', 'eq. (8) assumptions, exchange'),
        (workers.Seat, 'take_back', 'eq. (8) assumptions, exchange'),
        (workers.Seat, 'fly', 'eq. (8) assumptions, exchange'),
        (metrics.SwarmEvaluator, 'evaluate', 'metrics'),
        (records.RunRecord, 'add_plan', 'run record'),
        (records.RunRecord, 'add_metrics', 'run record'),
        (simulator.Simulator, '_fly', 'simulator loop, leader, rest'),
    )
    for cls, name, label in stages:
        setattr(cls, name, timed(label, getattr(cls, name)))
    vehicles = fleet.fleet

    def timed_fleet(*args: Any, **kwargs: Any) -> Any:
        f = vehicles(*args, **kwargs)
        f.step = timed('vehicles', f.step)
        f.odometry = timed('vehicles', f.odometry)
        return f
    simulator.fleet = timed_fleet     # type: ignore[assignment]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--ticks', type=int, default=150)
    ap.add_argument('--repeat', type=int, default=3, help='runs with the solve alone timed (the median is given)')
    ns = ap.parse_args()
    cfg = load_config(ns.config).with_overrides(ticks=ns.ticks)
    agent_ticks = len(cfg.ids) * (ns.ticks + 1)
    sim = simulator.Simulator(cfg)     # a first run: the imports, caches and allocator warmed
    sim.run()
    # the ratio: runs with only the solver calls timed (a timer per call), everything else as it runs
    instrument(solve_only=True)
    rows = []
    for _ in range(ns.repeat):
        TOTALS.clear()
        sim = simulator.Simulator(cfg)
        sim.run()
        wall, solve = sim.wall_time or 0.0, TOTALS[SOLVE]
        rows.append(((wall - solve) / solve, wall, solve))
    rows.sort()
    ratio, wall, solve = rows[len(rows) // 2]
    # the breakdown: every stage timed (the timers' own cost lands in the stages: small ones look larger)
    TOTALS.clear()
    instrument()
    sim = simulator.Simulator(cfg)
    sim.run()
    timed_total = sim.wall_time or 0.0
    staged = TOTALS[SOLVE]
    print(f'{Path(ns.config).name}: {len(cfg.ids)} UAVs, ticks 0..{ns.ticks}, {agent_ticks} agent-ticks; '
          f'run {wall:.2f} s with the solve alone timed (median of {ns.repeat}), {timed_total:.2f} s with every stage')
    print('| stage (every stage timed) | us per agent-tick | x the solve |')
    print('|---|---|---|')
    for label, spent in sorted(TOTALS.items(), key=lambda kv: -kv[1]):
        print(f'| {label} | {spent / agent_ticks * 1e6:.1f} | {spent / staged:.2f} |')
    print(f'| **everything but the solve** (the runs with the solve alone timed: '
          f'{", ".join(f"{r[0]:.2f}" for r in rows)}) | {(wall - solve) / agent_ticks * 1e6:.1f} '
          f'(the solve {solve / agent_ticks * 1e6:.1f}) | **{ratio:.2f}** |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
