"""What the time budget's iteration callback costs a solve (core.controller._Deadline).

Records the local problems of a run of config/paper.yaml (one every ``--every`` agent-ticks), then
solves each again from its warm start with three builds of the same NLP solver, alternated:
without an iteration callback, with the callback called through ``eval`` (every iterate converted to
DM and back, as before this bench), and with the callback called on the solver's buffers
(``eval_buffer``, what core.controller builds). Prints each build's median per solve, the ratio to
the build without a callback, and the callback's cost per solve.

    python bench/deadline_callback.py [--config config/paper.yaml] [--every 5] [--repeat 5]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core import controller  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402


class _ThroughEval(controller._Deadline):
    """The deadline called as a plain Callback: its inputs converted to DM at every iteration."""

    def has_eval_buffer(self) -> bool:
        return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--every', type=int, default=5, help='record one local problem in this many')
    ap.add_argument('--repeat', type=int, default=5, help='solves of each problem per build and round')
    ns = ap.parse_args()
    recorded: list[tuple[controller.LocalMPC, np.ndarray, np.ndarray]] = []
    seen = [0]
    run = controller.LocalMPC._run

    def record(self: controller.LocalMPC, solver: Any, w0: np.ndarray, p: np.ndarray) -> Any:
        seen[0] += 1
        if seen[0] % ns.every == 0:
            recorded.append((self, w0.copy(), p.copy()))
        return run(self, solver, w0, p)
    controller.LocalMPC._run = record         # type: ignore[method-assign]
    Simulator(load_config(ns.config)).run()
    controller.LocalMPC._run = run            # type: ignore[method-assign]

    builds: dict[int, dict[str, controller.InPlaceFunction]] = {}     # per shape (id of its NLP), the three builds
    keep: list[Any] = []                                    # the callbacks, alive while their solvers are
    for mpc, _, _ in recorded:
        if id(mpc._nlp) in builds:
            continue
        plugin, options = controller.solver_plugin(mpc.problem.solver)
        sizes = (len(mpc._lbx), len(mpc._lbg), mpc._nlp['p'].numel())
        through_eval, on_buffers = _ThroughEval('eval', *sizes), controller._Deadline('buffer', *sizes)
        keep += [through_eval, on_buffers]
        fixed = {**mpc._bounds, 'lam_x0': np.zeros(sizes[0]), 'lam_g0': np.zeros(sizes[1])}
        variants = (('no callback', dict(options)),
                    ('callback via eval', dict(options, iteration_callback=through_eval)),
                    ('callback on buffers', dict(options, iteration_callback=on_buffers)))
        builds[id(mpc._nlp)] = {
            name: controller.InPlaceFunction(ca.nlpsol(name.replace(' ', '_'), plugin, mpc._nlp, opts), fixed)
            for name, opts in variants}
    times: dict[str, list[float]] = {name: [] for name in ('no callback', 'callback via eval', 'callback on buffers')}
    for mpc, w0, p in recorded:
        for name, fast in builds[id(mpc._nlp)].items():
            start = time.perf_counter()
            for _ in range(ns.repeat):
                fast(w0, p)
            times[name].append((time.perf_counter() - start) / ns.repeat)
    base = float(np.median(times['no callback']))
    print(f'{ns.config}: {len(recorded)} recorded local problems, {len(builds)} shapes, each solved '
          f'{ns.repeat}x per build')
    print('| build | median us per solve | x no callback | callback us per solve |')
    print('|---|---|---|---|')
    for name, values in times.items():
        median = float(np.median(values))
        print(f'| {name} | {median * 1e6:.1f} | {median / base:.2f} | {(median - base) * 1e6:.1f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
