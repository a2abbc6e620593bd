"""The in-process swarm on the paper's scenarios: the acceptance figures of the DMPC core."""
import gc
import subprocess
import sys

import pytest

from uav_dmpc.core.checks import check_rows
from uav_dmpc.core.config import load_config
from uav_dmpc.storage.records import read_csv, read_record


def run_sim(repo, tmp_path, config, *extra):
    out = tmp_path / 'out'
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(repo / config), '--out', str(out), *extra],
                          capture_output=True, text=True, timeout=600, cwd=repo)
    assert proc.returncode == 0, proc.stderr
    return out, proc.stdout


@pytest.fixture(scope='module')
def paper_run(repo, tmp_path_factory):
    out, stdout = run_sim(repo, tmp_path_factory.mktemp('paper'), 'config/paper.yaml')
    cfg = load_config(repo / 'config' / 'paper.yaml')
    return cfg, read_record(out, cfg.dt).trajectories, read_csv(out / 'metrics.csv'), stdout, out


def test_paper_scenario_is_safe_and_feasible_for_150_ticks(paper_run):
    cfg, traj, metrics, _, _ = paper_run
    first = [r for r in traj if r.tick <= 150]
    report = check_rows(cfg, first)
    assert report.ok(1e-6), report.worst
    assert report.min_inter_uav >= 1.2
    assert report.min_obstacle > 3.25
    assert report.fallbacks == 0
    assert all(m['safety'] == 1.0 for m in metrics if m['tick'] <= 150)


def test_paper_formation_recovers_after_the_obstacles(paper_run):
    _, _, metrics, _, _ = paper_run
    by_tick = {m['tick']: m for m in metrics}
    assert len(by_tick) == 201 and max(by_tick) == 200          # one row per tick k = 0..K
    worst = min(m['position_matching'] for m in metrics)
    assert worst < 0.8                                           # the obstacles do disturb the formation
    assert by_tick[200]['position_matching'] > 0.98 and by_tick[200]['velocity_consistency'] > 0.99
    tail = [by_tick[k]['position_matching'] for k in range(170, 201)]
    assert all(b >= a - 1e-6 for a, b in zip(tail, tail[1:], strict=False))    # still converging, not oscillating


def test_summary_reports_constraints_distances_and_solve_times(paper_run):
    stdout = paper_run[3]
    assert 'constraints (14c)-(14f): all hold' in stdout
    assert 'solve time per UAV-tick: median' in stdout and 'p95' in stdout and 'max' in stdout
    assert 'fallback plans: 0' in stdout


def test_csv_columns(paper_run):
    out = paper_run[4]
    assert (out / 'trajectories.csv').read_text().splitlines()[0] == (
        'tick,t,uav,px,py,pz,vx,vy,vz,ux,uy,uz,status,slack_speed,slack_height,slack_inter_uav,slack_obstacle,'
        'd_hat_x,d_hat_y,d_hat_z,solve_time')
    assert (out / 'metrics.csv').read_text().splitlines()[0] == (
        'tick,t,velocity_consistency,position_matching,communication_equilibrium,safety,'
        'velocity_alignment_baseline,position_matching_baseline,min_inter_uav_distance,min_obstacle_distance')
    leader = [r for r in paper_run[1] if r.uav == 0]
    assert leader and all(r.ux == r.uy == r.uz == 0 and r.status == 'reference' for r in leader)


def test_without_obstacles_the_formation_converges(repo, tmp_path):
    out, _ = run_sim(repo, tmp_path, 'config/scenarios/no_obstacles.yaml')
    metrics = read_csv(out / 'metrics.csv')
    last = metrics[-1]
    assert last['tick'] == 200
    assert last['velocity_consistency'] >= 0.999 and last['position_matching'] >= 0.999
    assert all(m['safety'] == 1.0 for m in metrics)


@pytest.mark.parametrize('scenario', ['scenario2', 'scenario3', 'scenario4'])
def test_table_3_scenarios_are_safe(repo, tmp_path, scenario):
    out, _ = run_sim(repo, tmp_path, f'config/scenarios/{scenario}.yaml')
    cfg = load_config(repo / 'config' / 'scenarios' / f'{scenario}.yaml')
    report = check_rows(cfg, read_record(out, cfg.dt).trajectories)
    assert report.ok(1e-6) and report.fallbacks == 0
    assert report.min_inter_uav >= 1.2 and report.min_obstacle > 3.25
    assert all(m['safety'] == 1.0 for m in read_csv(out / 'metrics.csv'))


def strip_solve_time(text):
    return [line.rsplit(',', 1)[0] for line in text.splitlines()]


def test_two_runs_write_identical_csvs(repo, tmp_path):
    a, _ = run_sim(repo, tmp_path / 'a', 'config/paper.yaml', '--steps', '60')
    b, _ = run_sim(repo, tmp_path / 'b', 'config/paper.yaml', '--steps', '60')
    assert (a / 'metrics.csv').read_bytes() == (b / 'metrics.csv').read_bytes()
    # solve_time is a wall-clock measurement; every other column is identical to the byte
    assert strip_solve_time((a / 'trajectories.csv').read_text()) == \
        strip_solve_time((b / 'trajectories.csv').read_text())


def test_lambda_override_and_bad_config_message(repo, tmp_path):
    out, stdout = run_sim(repo, tmp_path, 'config/paper.yaml', '--steps', '5', '--lambda', '43')
    assert 'lambda = 43' in stdout
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'include: {repo}/config/paper.yaml\nmpc: {{horizon: 0}}\n')
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(bad)], capture_output=True, text=True, cwd=repo)
    assert proc.returncode == 2
    assert f'{bad}: mpc.horizon: must be >= 1' in proc.stderr and 'Traceback' not in proc.stderr


def test_tune_finds_the_smallest_safe_lambda(repo):
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.tune', str(repo / 'config' / 'paper.yaml'),
                           '--low', '40', '--high', '60', '--resolution', '4', '--steps', '150'],
                          capture_output=True, text=True, timeout=600, cwd=repo)
    assert proc.returncode == 0, proc.stderr
    line = next(l for l in proc.stdout.splitlines() if l.startswith('smallest lambda'))
    found = float(line.split(':')[1].split()[0])
    assert 40 < found <= 60
    assert 'trade-off' in proc.stdout


def test_the_reproductions_verdict_on_the_scenarios_follows_the_data(repo):
    # issue 18, item 9: the sentence is computed; flip the data and it changes
    from uav_dmpc.analysis.reproduction import scenario_verdict
    from uav_dmpc.core.config import load_config
    from uav_dmpc.core.simulator import Simulator
    from uav_dmpc.storage.runs import Run
    cfg = load_config(repo / 'config' / 'paper.yaml').with_overrides(ticks=5)
    runs = [Run(f'scenario {n}', cfg, Simulator(cfg).run().record) for n in (1, 2)]
    assert scenario_verdict(runs) == 'the same in all 2: E3 = 1 throughout, no fallback.'
    record = runs[1].record
    record.metrics[3] = record.metrics[3]._replace(safety=0.5)
    record.trajectories[20] = record.trajectories[20]._replace(status='fallback')
    assert scenario_verdict(runs) == ('E3 = 1 with no fallback in 1 of 2; not in scenario 2 (min E3 0.5000, '
                                      '1 fallbacks).')


def test_a_uav_that_dies_is_lost_by_the_nodes_rule_its_neighbours_re_plan_without_it(repo):
    """Simulator(deaths=): UAV 4 dies at tick 5; N_4 = {2, 6} lose it at tick 6, the metrics at tick 5."""
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(repo / 'config' / 'paper.yaml').with_overrides(ticks=10)
    sim = Simulator(cfg, deaths={4: 5})
    result = sim.run()
    assert [k for k, plans in result.plans.items() if 4 in plans] == [0, 1, 2, 3, 4]
    assert [result.metrics[k].num_uavs for k in (4, 5, 10)] == [10, 9, 9]
    for i in (2, 6):
        assert 4 not in sim.agents[i].neighbour_ids
        assert sim.neighbours[i].events[0][:3] == (5, 4, 'lost')      # lost from its first missing plan
    assert sim.agents[8].neighbour_ids == cfg.graph.neighbours(8)    # the others keep theirs
    calm = Simulator(cfg).run()
    far = max(abs(result.plans[k][2].state - calm.plans[k][2].state).max() for k in range(6, 11))
    near = max(abs(result.plans[k][2].state - calm.plans[k][2].state).max() for k in range(0, 6))
    assert near == 0.0 and far > 1e-6       # uav2 flew as before until it re-planned without uav4
    with pytest.raises(ValueError, match='no tracking UAV 11 or tick 3'):
        Simulator(cfg, deaths={11: 3})


def test_lost_plans_are_extrapolated_a_silent_link_loses_the_neighbour_and_its_next_plan_brings_it_back(repo):
    """Simulator(drop_rate=): the agents' rules for lossy links (bringup --drop-rate), seeded."""
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(repo / 'config' / 'paper.yaml').with_overrides(ticks=30)
    a, b = Simulator(cfg, drop_rate=0.7, drop_seed=3), Simulator(cfg, drop_rate=0.7, drop_seed=3)
    ra, rb = a.run(), b.run()
    assert all((ra.plans[k][i].state == rb.plans[k][i].state).all() for k in ra.plans for i in ra.plans[k])
    receipts = 31 * sum(len(cfg.graph.neighbours(i)) for i in cfg.ids)
    assert 0.6 < a.injected_drops / receipts < 0.8
    events = [e for live in a.neighbours.values() for e in live.events]
    assert any(e[2] == 'lost' for e in events) and any(e[2] == 'rejoined' for e in events)
    assert 'neighbours lost' in a.link_summary()
    # every UAV planned every tick: links lose plans, never a UAV
    assert all(len(ra.plans[k]) == 11 for k in ra.plans)
    calm = Simulator(cfg).run()
    assert max(abs(ra.plans[30][i].state - calm.plans[30][i].state).max() for i in cfg.ids) > 1e-3


@pytest.mark.parametrize('config, extra, jobs', [
    ('paper.yaml', {'deaths': {4: 12}, 'drop_rate': 0.5, 'drop_seed': 2}, 2),
    ('scenarios/mission.yaml', {}, 2),
    ('scenarios/gusty.yaml', {'deaths': {7: 20}}, 2),    # lagged vehicles in gusts, noisy odometry
    ('paper.yaml', {'deaths': {4: 12}}, 3)])             # workers whose agents hear another worker's
def test_the_agents_solved_in_worker_processes_are_the_same_run_to_0_m(repo, config, extra, jobs):
    """Sim --jobs N (issue 20 item 3): a death, lossy links, an obstacle set that grows the problems.

    Each agent's exchange of plans (eq. 8, its links' losses, lost and rejoined neighbours) is done
    in its own worker: the links' account after the run is the one-process run's too. So are its
    vehicle's gusts and odometry noise, drawn in the worker that flies it, and the true states scored.
    """
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(repo / 'config' / config).with_overrides(ticks=45)
    a, b = Simulator(cfg, **extra), Simulator(cfg, jobs=jobs, **extra)
    assert sorted(b.vehicles.state) == sorted(b.crew.here.agents)    # the workers fly the rest
    one, two = a.run(), b.run()
    # the true states recorded, every column but the wall clock's solve_time (the last)
    assert [r[:-1] for r in one.record.sorted_trajectories()] == [r[:-1] for r in two.record.sorted_trajectories()]
    assert (a.injected_drops, a.link_summary()) == (b.injected_drops, b.link_summary())
    assert {i: live.events for i, live in a.neighbours.items()} == {i: live.events for i, live in b.neighbours.items()}
    if extra.get('drop_rate'):
        assert a.injected_drops > 0 and 'neighbours lost' in a.link_summary()
    assert one.plans.keys() == two.plans.keys()
    for k, plans in one.plans.items():
        assert plans.keys() == two.plans[k].keys()
        for i, p in plans.items():
            q = two.plans[k][i]
            assert (p.states == q.states).all() and (p.inputs == q.inputs).all(), (k, i)
            assert (p.status, p.iterations, p.fallback_count) == (q.status, q.iterations, q.fallback_count)
    assert one.metrics == two.metrics


def test_agents_sharing_their_solvers_fly_as_agents_with_solvers_of_their_own(repo):
    """core.controller.SolverShare: one build per shape of problem, yet each agent's solves are its own.

    IPOPT carries state from one solve to the next of the same memory, so a run whose agents
    inherited another's (a run before it in the process, or a neighbour dropped and rebuilt) would
    fly differently: every run here is the one of agents that each built their own solvers.
    """
    from uav_dmpc.core.agent import TrackingAgent
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(repo / 'config' / 'scenarios' / 'scenario3.yaml').with_overrides(ticks=150)
    shared = Simulator(cfg, deaths={4: 40}, drop_rate=0.3, drop_seed=1)
    assert len({id(a.mpc._functions) for a in shared.agents.values()}) < len(cfg.ids)   # built once per shape
    first = shared.run()
    del shared
    gc.collect()     # the first run's agents gone: their memories back in the Functions' pools
    again = Simulator(cfg, deaths={4: 40}, drop_rate=0.3, drop_seed=1).run()
    alone = Simulator(cfg, deaths={4: 40}, drop_rate=0.3, drop_seed=1)
    alone.agents.update({i: TrackingAgent(cfg, i) for i in cfg.ids})    # each its own solvers, no share
    own = alone.run()
    for run in (again, own):
        assert run.plans.keys() == first.plans.keys()
        for k, plans in first.plans.items():
            assert all((p.states == run.plans[k][i].states).all() and p.iterations == run.plans[k][i].iterations
                       for i, p in plans.items()), k


KILLED_WORKER = '''
import os, signal, sys
from uav_dmpc.core.config import load_config
from uav_dmpc.core.simulator import Simulator
if __name__ == '__main__':
    sim = Simulator(load_config(sys.argv[1]).with_overrides(ticks=20), jobs=2)
    os.kill(sim.crew.procs[0].pid, signal.SIGKILL)
    try:
        sim.run()
    except Exception as exc:
        print(type(exc).__name__, exc)
'''


def test_a_simulator_worker_killed_is_an_error_not_a_hang(repo, tmp_path):
    """With --jobs, the simulator's own copy of a worker's pipe end once kept a dead worker's pipe open forever."""
    script = tmp_path / 'killed.py'
    script.write_text(KILLED_WORKER)
    proc = subprocess.run([sys.executable, str(script), str(repo / 'config' / 'paper.yaml')], capture_output=True,
                          text=True, timeout=120, cwd=repo)
    assert 'RunFailed a simulator worker process ended unexpectedly (exit code -9)' in proc.stdout, proc.stderr
