"""The reproduction report of Drones 2025, 9, 366: docs/reproduction.md and docs/figures/.

Section 5.1 (without and with
obstacles), 5.2 (Table 3 scenarios 1-4) and 5.3 (Table 4 lambda cases and the tuned
lambda, flown as the campaign config/campaigns/lambda.yaml) of Drones 2025, 9, 366, each
claim of the paper beside the value measured here, plus one distributed run compared with the
in-process simulator.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core.campaign import campaign_from_mapping, expand
from ..core.config import SwarmConfig, load_config
from ..core.errors import RunFailed
from ..core.records import METRICS_COLUMNS
from ..core.simulator import Simulator, TickCallback
from ..core.summary import solve_time_stats
from ..core.tuning import bisect
from ..launch.campaign import WEIGHT, run_campaign
from ..storage.campaign import run_dir
from ..storage.records import read_record
from ..storage.runs import Run, load_folder
from ..storage.share import SOURCE_TREE
from .figures import plot_comparison, plot_metrics, plot_speeds, plot_trajectories_2d, plot_trajectories_3d

REPO = SOURCE_TREE
SCEN = REPO / 'config' / 'scenarios'
LAMBDA_CAMPAIGN = REPO / 'config' / 'campaigns' / 'lambda.yaml'
STATE_FIELDS = ('px', 'py', 'pz', 'vx', 'vy', 'vz')
Log = Callable[[str], None]
ProgressFor = Callable[[str, int], TickCallback]    # (label, ticks) -> a simulation's on_tick


def simulate(path: Path, label: str, weight: float | None = None, progress: ProgressFor | None = None) -> Run:
    cfg = load_config(path).with_overrides(obstacle_weight=weight)
    result = Simulator(cfg).run(on_tick=progress(label, cfg.ticks) if progress else None)
    return Run(label, cfg, result.record)


def lambda_runs(tuned: float, log: Log = print) -> list[Run]:
    """Table 4's weights and the tuned one: the campaign config/campaigns/lambda.yaml on a local Dask cluster."""
    spec = yaml.safe_load(LAMBDA_CAMPAIGN.read_text())
    weights = list(spec['vary']['mpc.obstacle_weight'])
    spec['vary']['mpc.obstacle_weight'] = weights + ([] if tuned in weights else [tuned])
    c = campaign_from_mapping(spec, LAMBDA_CAMPAIGN)
    runs = expand(c)
    with tempfile.TemporaryDirectory() as tmp:
        log(f'  the lambda cases as a campaign ({LAMBDA_CAMPAIGN.relative_to(REPO)}, {len(runs)} runs) ...')
        rows = run_campaign(c, runs, Path(tmp), workers=min(len(runs), os.cpu_count() or 1))
        failed = [r for r in rows if r['status'] != 'ok']
        if failed:
            raise RunFailed(f'lambda case {failed[0]["mpc.obstacle_weight"]}: {failed[0]["error"]}')
        return [load_folder(run_dir(Path(tmp), r.key), f'lambda = {r.values[WEIGHT]:g}' +
                            ('' if r.values[WEIGHT] in weights else ' (tuned)')) for r in runs]


# m: a UAV this close to d_det is on it, not within. With a large lambda the optimum sits on the
# kink of eq. (9) at d = d_det, where the last digits (1e-9 m) would decide a tick either way.
ON_THE_BOUNDARY = 1e-6


def avoidance(run: Run) -> dict[tuple[int, int], float]:
    """{(uav, obstacle index): seconds spent within d_det of the obstacle} (eq. 9 active)."""
    cfg = run.cfg
    out: dict[tuple[int, int], float] = {}
    for r in run.trajectories():
        if r.uav == 0:
            continue
        for h, (ox, oy) in enumerate(cfg.obstacles):
            if np.hypot(r.px - ox, r.py - oy) < cfg.safety.detection_range - ON_THE_BOUNDARY:
                out[(r.uav, h)] = out.get((r.uav, h), 0.0) + cfg.dt
    return out


def stats(run: Run) -> dict[str, Any]:
    m = [r._asdict() for r in run.metrics()]
    t = run.trajectories()
    speeds = [np.linalg.norm(r.velocity) for r in t if r.uav]
    return {
        'final': m[-1], 'first': m[0],
        'min': {k: min(r[k] for r in m) for k in METRICS_COLUMNS[2:]},
        'mean': {k: float(np.mean([r[k] for r in m])) for k in METRICS_COLUMNS[2:]},
        'speed': (min(speeds), max(speeds)),
        'fallbacks': sum(r.status == 'fallback' for r in t),
    }


PAPER_AVOIDERS = {0: {3: 0.6, 5: 1.2}, 1: {2: 1.2, 4: 1.2}}   # Section 5.1, seconds


def e2_note(run: Run) -> str:
    cfg = run.cfg
    d = sorted({round(float(np.linalg.norm(cfg.uav(i).offset - cfg.uav(j).offset)), 2) for i, j in cfg.graph.edges})
    final = run.metrics()[-1].communication_equilibrium
    if len(d) == 1:
        return f'E2 reaches {final:.4f}: every link of the formation has the same length ({d[0]} m).'
    return (f'E2 settles at {final:.4f}, not 1: in the desired formation the links are {d[0]}..{d[-1]} m long, so a '
            'UAV whose neighbours sit at different distances never sees equal capacities (eq. 20); E2 = 1 needs '
            'equal neighbour distances, which the paper\'s Figure 1 may have had.')


def avoidance_note(av: dict[tuple[int, int], float]) -> str:
    parts = []
    for h, paper in PAPER_AVOIDERS.items():
        ours = {u: t for (u, hh), t in av.items() if hh == h}
        same = set(ours) == set(paper)
        parts.append(f'obstacle {h + 1}: the paper names UAVs {sorted(paper)}, here UAVs {sorted(ours)} come within '
                     f'd_det ({"the same UAVs" if same else "not the same set"}; '
                     + ', '.join(f'UAV {u} {ours.get(u, 0.0):.1f} s vs {paper[u]:.1f} s' for u in sorted(paper)) + ')')
    return ('Which UAVs avoid which obstacle: ' + '; '.join(parts) + '. We measure the avoidance as the time within '
            'd_det (the paper does not define its durations), at the 0.2 s tick resolution.')


def lambda_note(runs: Sequence[Run], tuned: float) -> str:
    by = {r.label: stats(r) for r in runs}
    unsafe = [r.label.replace('lambda = ', '') for r in runs if by[r.label]['min']['safety'] < 1.0]
    ref, best = by['lambda = 100'], next(v for k, v in by.items() if k.startswith(f'lambda = {tuned:g}'))
    keys = ('velocity_consistency', 'position_matching', 'communication_equilibrium')
    better = [k for k in keys if best['min'][k] > ref['min'][k]]
    text = ('The paper: lambda = 42 lets E3 drop below 1, 43 keeps it at 1, and 43 mitigates the decline of the '
            f'other metrics that 100 causes. Measured: E3 drops below 1 for lambda = {", ".join(unsafe) or "none"}; '
            f'the smallest safe weight here is {tuned:g}. Against lambda = 100 it keeps higher minima of '
            f'{", ".join(better) or "none of the other metrics"}, the trade-off the paper reports. ')
    if tuned != 43:
        text += ('Our threshold differs from 43: it depends on the topology (a chain passes one UAV\'s avoidance on '
                 'to its neighbours) and on P_i, neither given in the paper.')
    return text


def f4(x: float) -> str:
    return f'{x:.4f}'


def fig(out: Path, name: str, fn: Callable[[Any, Path], None], arg: Any) -> str:
    fn(arg, out / 'figures' / name)
    return f'![{name}](figures/{name})'


def distributed_check(cfg_path: Path, ticks: int) -> tuple[float | None, list[str]]:
    """One `bringup --rate max` run against the simulator: the largest state difference (m) and wall time."""
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(cfg_path), '--rate', 'max', '--ticks', str(ticks),
               '--out', str(tmp / 'run'), '--record', str(tmp / 'bag'), '--no-progress', '--domain-id', '97']
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, cwd=REPO)
        if proc.returncode != 0:
            return None, proc.stderr.strip().splitlines()[-1:]
        cfg = load_config(cfg_path).with_overrides(ticks=ticks)
        sim = {(r.tick, r.uav): r for r in Simulator(cfg).run().record.trajectories}
        worst = 0.0
        for r in read_record(tmp / 'run', cfg.dt).trajectories:
            ref = sim[(r.tick, r.uav)]
            worst = max(worst, max(abs(getattr(r, c) - getattr(ref, c)) for c in STATE_FIELDS))
        startup = [line for line in proc.stdout.splitlines() if line.startswith('start-up')]
        return worst, startup


@dataclass
class Study:
    """Every run the report describes."""

    free: Run                  # Section 5.1 without obstacles
    obst: Run                  # Section 5.1 with obstacles (= scenario 1)
    scenarios: list[Run]       # Section 5.2, Table 3
    lambdas: list[Run]         # Section 5.3, Table 4 and the tuned weight
    tuned: float
    distributed: tuple[float | None, list[str]]   # largest state difference bringup vs sim, and a note


def run_study(skip_distributed: bool, log: Log = print, progress: ProgressFor | None = None) -> Study:
    log('simulating Section 5.1 ...')
    free = simulate(SCEN / 'no_obstacles.yaml', 'no obstacles', progress=progress)
    obst = simulate(REPO / 'config' / 'paper.yaml', 'with obstacles', progress=progress)
    log('simulating Section 5.2 ...')
    scenarios = [Run('scenario 1', obst.cfg, obst.record)]
    scenarios += [simulate(SCEN / f'scenario{n}.yaml', f'scenario {n}', progress=progress) for n in (2, 3, 4)]
    log('bisection of lambda (Section 5.3) ...')
    tuned, _ = bisect(obst.cfg, 0.0, 100.0, 1.0, log=log, progress=progress)
    if tuned is None:
        raise RunFailed('no lambda up to 100 keeps E3 = 1 on the paper scenario')
    lambdas = lambda_runs(tuned, log)
    distributed: tuple[float | None, list[str]] = (None, ['skipped']) if skip_distributed else \
        distributed_check(REPO / 'config' / 'paper.yaml', obst.cfg.ticks)
    return Study(free, obst, scenarios, lambdas, tuned, distributed)


def introduction(st: Study) -> list[str]:
    return ['# Reproduction of Drones 2025, 9, 366 with uav_dmpc', '',
             'Regenerated by `make reproduce` (`python -m uav_dmpc.reproduce`); every number below is measured by',
             'that command on the in-process simulator (`uav_dmpc.sim`, the same solver the distributed nodes run),',
             f'{st.obst.cfg.ticks} ticks of {st.obst.cfg.dt:g} s = {st.obst.cfg.ticks * st.obst.cfg.dt:g} s per run. '
             'The paper leaves some things open; our choices are in `config/paper.yaml`:',
             'the topology of Figure 1 (missing from the text) is UAVs 1 and 2 linked to the leader and two chains',
             '1-3-5-7-9 and 2-4-6-8-10 joined by 1-2; P_i = I; the garbled Table 3 read as in `config/scenarios/`.',
             'Where our numbers differ from the paper, these choices are the first suspects.', '']


def section_5_1(st: Study, out: Path) -> list[str]:
    s_free, s_obst = stats(st.free), stats(st.obst)
    free_end, obst_end, free_0 = s_free['final'], s_obst['final'], s_free['first']
    lim = st.obst.cfg.limits
    av = avoidance(st.obst)
    lines = ['## 5.1 Formation without and with obstacles', '',
             '| claim of the paper | measured here |', '| --- | --- |',
             f'| without obstacles E1,1, E1,2 and E2 approach 1 | at {end_time(st.free):g} s: '
             f'E1,1 {f4(free_end["velocity_consistency"])}, '
             f'E1,2 {f4(free_end["position_matching"])}, E2 {f4(free_end["communication_equilibrium"])} |',
             f'| without obstacles E3 stays 1 | min E3 {f4(s_free["min"]["safety"])} |',
             f'| speeds stay within [V_min, V_max] = [{lim.speed_min:g}, {lim.speed_max:g}] m/s | without obstacles '
             f'{s_free["speed"][0]:.3f}..{s_free["speed"][1]:.3f}, '
             f'with {s_obst["speed"][0]:.3f}..{s_obst["speed"][1]:.3f} m/s |',
             '| UAV 3 and UAV 5 take about 0.6 s and 1.2 s to avoid the first obstacle; UAV 2 and UAV 4 about 1.2 s '
             'for the second | time within d_det of each obstacle: ' + '; '.join(
                 f'obstacle {h + 1}: ' + ', '.join(f'UAV {u} {t:.1f} s' for (u, hh), t in sorted(av.items()) if hh == h)
                 for h in range(len(st.obst.cfg.obstacles))) + ' |',
             f'| with obstacles the metrics fluctuate, then approach 1 after the second obstacle | minima E1,1 '
             f'{f4(s_obst["min"]["velocity_consistency"])}, E1,2 {f4(s_obst["min"]["position_matching"])}, E2 '
             f'{f4(s_obst["min"]["communication_equilibrium"])}; at {end_time(st.obst):g} s E1,1 '
             f'{f4(obst_end["velocity_consistency"])}, '
             f'E1,2 {f4(obst_end["position_matching"])}, E2 {f4(obst_end["communication_equilibrium"])} |',
             f'| with obstacles E3 stays 1 | min E3 {f4(s_obst["min"]["safety"])}, min obstacle distance '
             f'{s_obst["min"]["min_obstacle_distance"]:.3f} m (E3 = 1 needs >= {e3_distance(st.obst.cfg):g} m) |',
             f'| the comparison metrics (23), (24) equal 1 at t = 0, the paper\'s do not | t = 0: eq. (23) '
             f'{f4(free_0["velocity_alignment_baseline"])}, eq. (24) {f4(free_0["position_matching_baseline"])}; '
             f'E1,1 {f4(free_0["velocity_consistency"])}, E1,2 {f4(free_0["position_matching"])} |',
             '',
             e2_note(st.free), avoidance_note(av), '']
    lines += [fig(out, 'fig2a_3d_no_obstacles.png', plot_trajectories_3d, st.free),
              fig(out, 'fig2b_3d_obstacles.png', plot_trajectories_3d, st.obst), '',
              fig(out, 'fig3a_2d_no_obstacles.png', plot_trajectories_2d, st.free),
              fig(out, 'fig3b_2d_obstacles.png', plot_trajectories_2d, st.obst), '',
              fig(out, 'fig4a_speeds_no_obstacles.png', plot_speeds, st.free),
              fig(out, 'fig4b_speeds_obstacles.png', plot_speeds, st.obst), '',
              fig(out, 'fig5_metrics.png', plot_metrics, [st.free, st.obst]), '',
              fig(out, 'fig6_comparison_no_obstacles.png', plot_comparison, [st.free]),
              fig(out, 'fig7_comparison_obstacles.png', plot_comparison, [st.obst]), '']
    return lines


def end_time(run: Run) -> float:
    """s: the time of a run's last tick (what 'at the end' means in the tables)."""
    return run.record.sorted_metrics()[-1].t


def e3_distance(cfg: SwarmConfig) -> float:
    """m: the obstacle distance at which E3 of eq. (21) falls below 1, (d_o,saf + d_det) / 2."""
    return 0.5 * (cfg.safety.obstacle_distance + cfg.safety.detection_range)


def scenario_verdict(runs: Sequence[Run]) -> str:
    """What the scenarios of Section 5.2 show, from their data: which kept E3 = 1 with no fallback, which did not."""
    failing = []
    for run in runs:
        s = stats(run)
        why = [f'min E3 {f4(s["min"]["safety"])}'] if s['min']['safety'] < 1.0 else []
        why += [f'{s["fallbacks"]} fallbacks'] if s['fallbacks'] else []
        if why:
            failing.append(f'{run.label} ({", ".join(why)})')
    if not failing:
        return f'the same in all {len(runs)}: E3 = 1 throughout, no fallback.'
    kept = len(runs) - len(failing)
    return f'E3 = 1 with no fallback in {kept} of {len(runs)}; not in ' + '; '.join(failing) + '.'


def section_5_2(st: Study, out: Path) -> list[str]:
    lines = ['## 5.2 Scenarios of Table 3', '', '| scenario | obstacles | min obstacle distance (m) | min E3 | '
              f'fallbacks | E1,2 at {end_time(st.obst):g} s |', '| --- | --- | --- | --- | --- | --- |']
    for run in st.scenarios:
        s = stats(run)
        lines.append(f'| {run.label} | {run.cfg.obstacles.tolist()} | {s["min"]["min_obstacle_distance"]:.3f} | '
                     f'{f4(s["min"]["safety"])} | {s["fallbacks"]} | {f4(s["final"]["position_matching"])} |')
    lines += ['', f'The paper: the UAVs avoid the obstacles in all four scenarios and E3 stays 1. '
              f'Measured: {scenario_verdict(st.scenarios)}', '']
    lines += [fig(out, f'fig9_2d_{run.label.replace(" ", "")}.png', plot_trajectories_2d, run) for run in st.scenarios]
    lines += ['', fig(out, 'fig10_metrics_scenarios.png', plot_metrics, st.scenarios), '']
    return lines


def section_5_3(st: Study, out: Path) -> list[str]:
    lines = ['## 5.3 The obstacle weight (Table 4)', '',
              f'The paper finds lambda = 43 the smallest weight keeping E3 = 1. `python -m uav_dmpc.tune` '
              f'(bisection, resolution 1) finds **{st.tuned:g}** here.', '',
              '| lambda | min E3 | min / mean E1,1 | min / mean E1,2 | min / mean E2 |',
              '| --- | --- | --- | --- | --- |']
    for run in st.lambdas:
        s = stats(run)
        lines.append(f'| {run.label.replace("lambda = ", "")} | {f4(s["min"]["safety"])} | '
                     + ' | '.join(f'{f4(s["min"][k])} / {f4(s["mean"][k])}' for k in
                                  ('velocity_consistency', 'position_matching', 'communication_equilibrium')) + ' |')
    lines += ['', lambda_note(st.lambdas, st.tuned), '',
              fig(out, 'fig11_metrics_lambda.png', plot_metrics, st.lambdas), '']
    return lines


def distributed_section(st: Study) -> list[str]:
    worst, note = st.distributed
    lines = ['## The distributed run', '']
    if worst is None:
        lines.append(f'Not run ({" ".join(note)}).')
    else:
        lines.append(f'`python -m uav_dmpc.bringup config/paper.yaml --rate max` (one process per UAV over ROS 2, '
                     f'{st.obst.cfg.ticks} ticks) against the simulator: largest state difference **{worst:.3g}** m. '
                     f'{" ".join(note)}.')
    solves = solve_time_stats(st.obst.trajectories())
    assert solves is not None, 'the obstacle run has tracking UAVs'
    sol, cons = st.obst.cfg.solver, st.obst.cfg.constraints
    solver = ('IPOPT' if sol.backend == 'ipopt' else f'SQP + {sol.qpsol}') + (
        f' with an {sol.rescue.upper() if sol.rescue == "ipopt" else sol.rescue} rescue' if sol.rescue else '')
    lines += ['', f'Solver: per-solve median {solves[0] * 1e3:.3f} ms, p95 {solves[1] * 1e3:.3f} ms, '
              f'p99 {solves[2] * 1e3:.3f} ms, max {solves[3] * 1e3:.3f} ms ({solves[4]} solves of the obstacle run, '
              f'{solver}, {cons.mode} state constraints).', '']
    return lines


def reports_section(st: Study, out: Path, log: Log = print) -> list[str]:
    """One interactive report (uav_dmpc.report) per scenario, in OUT/reports/, linked from the text."""
    from .report import write_report as write_html
    (out / 'reports').mkdir(exist_ok=True)
    pages = [('no_obstacles', [st.free]), *((run.label.replace(' ', ''), [run]) for run in st.scenarios),
             ('lambda', st.lambdas)]
    lines = ['## Interactive reports', '',
             'One self-contained HTML page per scenario (`python -m uav_dmpc.report`: trajectories with a time slider, '
             'the metrics with the obstacle windows shaded, the constraint margins, the summary). Written by '
             '`make reproduce` into `docs/reports/`, not kept in git (about 5 MB each: plotly.js is inline so they '
             'open offline):', '']
    for name, runs in pages:
        log(f'writing reports/{name}.html ...')
        write_html(runs, out / 'reports' / f'{name}.html', f'Drones 2025, 9, 366 reproduced: {name}')
        lines.append(f'- [{name}](reports/{name}.html): {", ".join(r.label for r in runs)}')
    return [*lines, '']


def write_report(out: Path, skip_distributed: bool = False, log: Log = print,
                 progress: ProgressFor | None = None) -> Path:
    """Run the study and write OUT/reproduction.md, OUT/figures/*.png and OUT/reports/*.html; returns the path.

    ``progress(label, ticks)`` gives each simulation's on_tick (the tool's live line).
    """
    (out / 'figures').mkdir(parents=True, exist_ok=True)
    st = run_study(skip_distributed, log, progress)
    lines = introduction(st) + section_5_1(st, out) + section_5_2(st, out) + section_5_3(st, out) + \
        distributed_section(st) + reports_section(st, out, log)
    path = out / 'reproduction.md'
    path.write_text('\n'.join(lines))
    return path
