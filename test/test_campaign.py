"""Campaigns (issue 21): a file of what to vary, its runs on Dask, the table, resuming, a real cluster."""
import html
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from helpers.browser import PROBE, find_chromium, render
from helpers.procs import read_line, reap

from uav_dmpc.cli.campaign import main as campaign_main
from uav_dmpc.core.campaign import MEASURES, Flown, expand, load_campaign, measure
from uav_dmpc.storage.campaign import read_metrics, read_table
from uav_dmpc.storage.runs import load_folder

REPO = Path(__file__).resolve().parent.parent
DETERMINISTIC = [m for m, v in MEASURES.items() if not v.timing]


def write(tmp_path, text, name='c.yaml'):
    path = tmp_path / name
    path.write_text(text.replace('BASE', str(REPO / 'config' / 'paper.yaml')))
    return path


def campaign(args, timeout=300, **popen):
    return subprocess.run([sys.executable, '-m', 'uav_dmpc.campaign', *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO, **popen)


@pytest.mark.parametrize(('body', 'words'), [
    ('vary: {mpc.obstacle_wieght: [43, 100]}',
     "vary.mpc.obstacle_wieght: unknown key (did you mean 'mpc.obstacle_weight'?)"),
    ('vary: {plant.seed: {range: [3, 3]}}', 'vary.plant.seed: range [3, 3] is empty'),
    ('vary: {plant.seed: []}', 'vary.plant.seed: an empty list'),
    ('vary: {plant.disturbance.std: {gauss: [0, 1]}}', "unknown range or distribution 'gauss'"),
    ('vary: {plant.disturbance.std: {uniform: [0.3]}}', 'uniform needs [low, high] (two numbers)'),
    ('vary: {plant.disturbance.std: {normal: [0.1, -1]}}', 'normal needs [mean, std >= 0]'),
    ('vary: {mpc.horizon: [5, 0]}', 'the run mpc.horizon=0 is not a valid configuration: mpc.horizon'),
    ('vary: {uavs.11.initial_state: [[0, 0, 2, 3, 0, 0]]}', 'vary.uavs.11.initial_state: no UAV 11'),
    ('vary: {plant.seed: [0]}\nmeasures: [min_safty]', "unknown measure 'min_safty' (did you mean 'min_safety'?)"),
    ('vary: {obstacles: {obstacle_field: {count: 2, region: [[0, 0], [0, 5]]}}}', 'obstacle_field.region'),
    ('vary: {plant.seed: [0]}\ndraw: 3', 'draw: unknown key'),
])
def test_a_bad_campaign_file_is_one_line_before_anything_runs(tmp_path, capsys, body, words):
    path = write(tmp_path, f'base: BASE\nticks: 5\n{body}\n')
    code = campaign_main([str(path), '--out', str(tmp_path / 'out'), '--workers', '1'])
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / 'out').exists()     # nothing ran, no folder


def test_the_draws_are_seeded_by_what_they_are_so_adding_runs_keeps_the_others(tmp_path):
    one = write(tmp_path, 'base: BASE\nseed: 4\ndraws: 3\nvary:\n  mpc.obstacle_weight: [43, 100]\n'
                          '  plant.disturbance.std: {uniform: [0.0, 0.3]}\n'
                          '  obstacles: {obstacle_field: {count: [1, 4], region: [[15, -20], [60, 20]], radius: [0, 1],'
                          ' clearance: 3.0}}\n', 'one.yaml')
    more = write(tmp_path, one.read_text().replace('[43, 100]', '[43, 60, 100]').replace('draws: 3', 'draws: 4'),
                 'more.yaml')
    other_seed = write(tmp_path, one.read_text().replace('seed: 4', 'seed: 5'), 'seed.yaml')
    a, b = expand(load_campaign(one)), expand(load_campaign(one))
    assert [r.key for r in a] == [r.key for r in b] and len(a) == 6
    assert {r.key for r in a} < {r.key for r in expand(load_campaign(more))}
    assert not {r.key for r in a} & {r.key for r in expand(load_campaign(other_seed))}
    for r in a:   # each draw is in the configuration it names, clear of the starts
        cfg = yaml.safe_load(r.text)
        assert cfg['plant']['disturbance']['std'] == r.values['plant.disturbance.std']
        field = r.values['obstacles']
        assert 1 <= len(field) <= 4 and len(cfg['obstacles']) == len(field)
        starts = [u['initial_state'][:2] for u in cfg['uavs']] + [cfg['leader']['initial_state'][:2]]
        for o in field:
            x, y = o['position'] if isinstance(o, dict) else o
            r_o = o['radius'] if isinstance(o, dict) else 0.0
            assert min(math.dist((x, y), s) for s in starts) >= 3.0 + r_o


def test_invalid_draws_are_named_in_the_table_and_marked_in_the_report(tmp_path):
    # d_det must exceed d_o,saf = 2.5: the draws below it are not runs, and say why
    path = write(tmp_path, 'base: BASE\nticks: 20\ndraws: 6\nvary:\n  safety.detection_range: {uniform: [1.0, 6.0]}\n')
    done = campaign([path, '--out', tmp_path / 'out', '--workers', '1'])
    assert done.returncode == 0, done.stderr
    rows = read_table(tmp_path / 'out' / 'runs.parquet').rows
    bad = [r for r in rows if r['status'] == 'invalid']
    good = [r for r in rows if r['status'] == 'ok']
    assert len(rows) == 6 and bad and good
    assert all(r['safety.detection_range'] <= 2.5 and 'detection_range' in r['error'] for r in bad)
    assert all(r['safety.detection_range'] > 2.5 and not r['error'] for r in good)
    assert f'{len(good)} ok, {len(bad)} failed or invalid' in done.stdout
    report = subprocess.run([sys.executable, '-m', 'uav_dmpc.report', str(tmp_path / 'out' / 'runs.parquet')],
                            capture_output=True, text=True, timeout=300, cwd=REPO)
    assert report.returncode == 0, report.stderr
    page = (tmp_path / 'out' / 'report.html').read_text()
    assert 'Failed and invalid runs' in page and all(html.escape(r['error']) in page for r in bad)
    # the worst run of min E3 (a short d_det: E3 falls soonest) has its own report, flown again from its config
    worst = min(good, key=lambda r: r['min_safety'])
    assert f'<a href="runs/{worst["key"]}/report.html">' in page
    assert (tmp_path / 'out' / 'runs' / worst['key'] / 'report.html').is_file()
    again = load_folder(tmp_path / 'out' / 'runs' / worst['key'])
    assert min(m.safety for m in again.metrics()) == worst['min_safety']
    chromium = find_chromium()
    if chromium is None:
        pytest.skip('no chromium on this machine (Debian: apt-get install chromium; .ci/run installs it)')
    _, errors, plots, _ = render(chromium, (tmp_path / 'out' / 'report.html').as_uri(), PROBE, timeout=120)
    assert not errors and plots is not None, errors
    # one figure a measure; a box of the runs and the red crosses of the invalid ones in each
    assert [p['id'] for p in plots] == [f'measure-{n}' for n in range(len(read_table(tmp_path / 'out').measures))]
    assert all(p['traces'] == 2 for p in plots), plots


def test_every_row_equals_sim_of_its_configuration(tmp_path):
    path = write(tmp_path, 'base: BASE\nticks: 40\nseed: 1\ndraws: 2\nmeasures: all\nvary:\n'
                           '  mpc.constraints: [hard, soft]\n  plant.disturbance.std: {uniform: [0.1, 0.4]}\n'
                           '  obstacles: {obstacle_field: {count: 3, region: [[15, -15], [45, 15]], clearance: 2.5}}\n')
    done = campaign([path, '--out', tmp_path / 'out', '--workers', '2'])
    assert done.returncode == 0, done.stderr
    table = read_table(tmp_path / 'out')
    assert len(table.rows) == 4 and all(r['status'] == 'ok' for r in table.rows)
    assert table.columns == ['mpc.constraints', 'plant.disturbance.std', 'obstacles']
    assert all(r['worker'].startswith('tcp://') for r in table.rows)   # the Dask worker that flew it
    for row in table.rows:
        folder = tmp_path / 'out' / 'runs' / row['key']
        sim = subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(folder / 'config.yaml'), '--quiet',
                              '--out', str(tmp_path / 'sim' / row['key'])], capture_output=True, text=True,
                             timeout=120, cwd=REPO)
        assert sim.returncode == 0, sim.stderr
        run = load_folder(tmp_path / 'sim' / row['key'])
        direct = measure(Flown(run.cfg, run.trajectories(), run.metrics()), DETERMINISTIC)
        assert {m: row[m] for m in DETERMINISTIC} == direct     # to 0 m: the same floats
        assert read_metrics(tmp_path / 'out', row['key']) == run.metrics()


def _rows_done(out):
    return {p.parent.name: p.read_bytes() for p in (out / 'runs').glob('*/row.json')}


def _wait_for_rows(out, proc, count, timeout):
    """Until ``count`` runs of the campaign ``proc`` are done; fails if it exits first or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while len(_rows_done(out)) < count:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, f'no {count} runs done within {timeout} s'
        time.sleep(0.05)


def test_a_killed_campaign_started_again_flies_only_the_rest(tmp_path):
    path = write(tmp_path, 'base: BASE\nticks: 60\nvary:\n  plant.seed: {range: [0, 10]}\n'
                           '  plant.disturbance.std: [0.2]\n')
    out = tmp_path / 'out'
    proc = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.campaign', str(path), '--out', str(out), '--workers', '1'],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_for_rows(out, proc, 3, 180)
        os.killpg(proc.pid, signal.SIGKILL)      # the campaign and its local cluster, at once
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        reap(proc)
    before = _rows_done(out)
    assert 3 <= len(before) < 10
    again = campaign([path, '--out', out, '--workers', '1'])
    assert again.returncode == 0, again.stderr
    assert f'({len(before)} from before)' in again.stdout
    after = _rows_done(out)
    assert len(after) == 10 and all(after[k] == v for k, v in before.items())   # not flown again
    rows = read_table(out).rows
    assert sorted(r['key'] for r in rows) == sorted(after) and all(r['status'] == 'ok' for r in rows)
    assert sorted(r['plant.seed'] for r in rows) == list(range(10))


def _wait_for(proc, words, timeout):
    deadline = time.monotonic() + timeout
    while True:
        line = read_line(proc, max(0.1, deadline - time.monotonic()))
        if words in line:
            return line


def test_a_dask_cluster_on_two_hosts_loses_a_worker_and_no_run(tmp_path, two_hosts):
    # a real scheduler and two workers, each its own process, the second on the other "host"
    # (network namespace); that worker is killed mid-campaign: its runs go to the first
    host_a, host_b = two_hosts
    net = subprocess.run(['ip', '-n', host_a, '-4', '-o', 'addr', 'show'], capture_output=True, text=True, check=True)
    address = next(w.split('/')[0] for line in net.stdout.splitlines() for w in line.split() if w.startswith('10.'))
    scheduler = f'tcp://{address}:8786'
    env = {**os.environ, 'DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT': '10s'}

    def start(host, *args):
        return subprocess.Popen(['ip', 'netns', 'exec', host, sys.executable, '-m', *args], cwd=REPO, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)

    procs = [start(host_a, 'distributed.cli.dask_scheduler', '--host', address, '--port', '8786',
                   '--no-dashboard')]
    try:
        _wait_for(procs[0], 'Scheduler at', 60)
        for host, name in ((host_a, 'wa'), (host_b, 'wb')):
            procs.append(start(host, 'distributed.cli.dask_worker', scheduler, '--nthreads', '1', '--no-nanny',
                               '--name', name, '--no-dashboard'))
            _wait_for(procs[-1], 'Registered to', 60)
        path = write(tmp_path, 'base: BASE\nticks: 60\nvary:\n  plant.seed: {range: [0, 12]}\n'
                               '  plant.disturbance.std: [0.2]\n')
        out = tmp_path / 'out'
        run = subprocess.Popen(['ip', 'netns', 'exec', host_a, sys.executable, '-m', 'uav_dmpc.campaign', str(path),
                                '--out', str(out), '--scheduler', scheduler], cwd=REPO, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(run)
        _wait_for_rows(out, run, 3, 180)
        procs[2].kill()                          # worker wb, SIGKILL, with a run in flight
        stdout, stderr = run.communicate(timeout=300)
        assert run.returncode == 0, stderr
    finally:
        for p in procs:
            reap(p)
    rows = read_table(out).rows
    assert sorted(r['plant.seed'] for r in rows) == list(range(12))          # each run once: none lost, none twice
    assert all(r['status'] == 'ok' for r in rows)
    assert len({r['key'] for r in rows}) == 12
    workers = {r['worker'] for r in rows}
    assert len(workers) == 2, workers       # both flew runs before wb died
    assert '12 ok, 0 failed' in stdout
    assert all(json.loads((out / 'runs' / r['key'] / 'row.json').read_text()) == r for r in rows)


def test_ctrl_c_stops_the_campaign_with_what_finished_in_the_table(tmp_path):
    path = write(tmp_path, 'base: BASE\nticks: 60\nvary:\n  plant.seed: {range: [0, 10]}\n'
                           '  plant.disturbance.std: [0.2]\n')
    out = tmp_path / 'out'
    proc = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.campaign', str(path), '--out', str(out), '--workers', '1'],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait_for_rows(out, proc, 2, 180)
        os.killpg(proc.pid, signal.SIGINT)        # Ctrl-C reaches the whole foreground group
        _, stderr = proc.communicate(timeout=120)
    finally:
        reap(proc)
    assert proc.returncode == 130, stderr
    assert 'stopped; the runs that finished are in' in stderr and 'Traceback' not in stderr, stderr
    done = _rows_done(out)
    rows = read_table(out).rows
    assert 2 <= len(rows) < 10 and sorted(r['key'] for r in rows) == sorted(done)


def test_a_run_that_fails_is_recorded_with_its_error_not_raised():
    from uav_dmpc.core.campaign import fly
    outcome = fly('k', 'dynamics: {dt: -1}\n', ['min_safety'], 'here')
    assert outcome.status == 'failed' and 'dynamics.dt' in outcome.error and outcome.worker == 'here'
    assert outcome.measures == {} and outcome.metrics == []


def test_tune_over_a_campaign_finds_the_lambda_safe_in_every_obstacle_field(tmp_path):
    # two fields of one obstacle right in the V's path: lambda = 0 leaves E3 < 1 in them, 100 keeps it at 1
    path = write(tmp_path, 'base: BASE\nticks: 80\nvary:\n  obstacles: [[[25, 11]], [[30, -6]]]\n')
    out = tmp_path / 'tune'
    args = [sys.executable, '-m', 'uav_dmpc.tune', '--campaign', str(path), '--out', str(out), '--workers', '2',
            '--resolution', '25']
    done = subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert done.returncode == 0, done.stderr
    best = float(done.stdout.split('smallest lambda keeping E3 = 1: ')[1].split()[0])
    assert 0 < best <= 100
    table = read_table(out)         # every probe's runs, each once, with the lambda it flew
    assert table.columns == ['obstacles', 'mpc.obstacle_weight']
    safe = {}
    for row in table.rows:
        w = row['mpc.obstacle_weight']
        assert yaml.safe_load((out / 'runs' / row['key'] / 'config.yaml').read_text())['mpc']['obstacle_weight'] == w
        safe.setdefault(w, []).append(row['min_safety'] >= 1.0)
    assert len(table.rows) == 2 * len(safe) and {0, 100, best} <= set(safe)
    assert all(safe[best]) and not all(safe[0])
    assert all(not all(v) for w, v in safe.items() if w < best)       # the smallest safe one probed
    before = _rows_done(out)
    again = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert again.returncode == 0, again.stderr
    assert f'smallest lambda keeping E3 = 1: {best:g} ' in again.stdout
    assert _rows_done(out) == before                                   # every probe's runs reused, none flown


def test_the_docs_measure_table_is_the_measures_declared():
    from uav_dmpc.core.campaign import measure_table
    text = (REPO / 'docs' / 'campaigns.md').read_text()
    table = text.split('<!-- measures:begin -->\n', 1)[1].split('<!-- measures:end -->', 1)[0]
    assert table == measure_table(), 'docs/campaigns.md: re-run python -m uav_dmpc.campaign --list-measures into it'
