"""The run record: named rows, and CSVs that read back to the very same values."""
import math

import numpy as np

from uav_dmpc.core.metrics import MetricsValue
from uav_dmpc.core.plan import FALLBACK, Plan
from uav_dmpc.core.records import METRICS_COLUMNS, TRAJECTORY_COLUMNS, RunRecord
from uav_dmpc.storage.records import read_record, write_record


def test_columns_are_the_metrics_fields():
    assert METRICS_COLUMNS == ('tick', 't') + MetricsValue.FIELDS
    assert TRAJECTORY_COLUMNS[:3] == ('tick', 't', 'uav') and TRAJECTORY_COLUMNS[-9:] == (
        'status', 'slack_speed', 'slack_height', 'slack_inter_uav', 'slack_obstacle', 'd_hat_x', 'd_hat_y', 'd_hat_z',
        'solve_time')


def test_a_record_reads_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(3)
    record = RunRecord(0.2)
    for tick in (1, 0):          # added out of order: the CSVs are sorted by tick, then UAV
        for uav in (2, 0, 1):
            record.add_plan(Plan(uav_id=uav, tick=tick, states=rng.normal(size=(6, 6)) / 3,
                                 inputs=rng.normal(size=(5, 3)), status=FALLBACK if uav == 2 else 'ok',
                                 solve_time=1e-4 * uav, slack=(0.1 * uav, 1 / 3, 0.0, 2e-7 * tick)))
        record.add_metrics(tick, MetricsValue(0.1, 1 / 3, 0.99, 1.0, -0.5, 0.7, 5.88, math.inf, 2))
    write_record(record, tmp_path)
    back = read_record(tmp_path, 0.2)
    assert back.trajectories == record.sorted_trajectories()
    assert back.metrics == record.sorted_metrics()
    assert [(r.tick, r.uav) for r in back.trajectories] == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]
    assert back.trajectories[-1].slack == (0.2, 1 / 3, 0.0, 2e-7)
    assert back.trajectories[2].status == 'fallback' and back.metrics[0].min_obstacle_distance == math.inf


def test_a_record_written_before_the_slack_columns_reads_with_no_slack(tmp_path):
    (tmp_path / 'trajectories.csv').write_text('tick,t,uav,px,py,pz,vx,vy,vz,ux,uy,uz,status,solve_time\n'
                                               '0,0.0,1,6.0,5.0,1.8,2.5,0.0,0.0,0.5,0.0,0.1,ok,0.0004\n')
    (tmp_path / 'metrics.csv').write_text(','.join(METRICS_COLUMNS) + '\n')
    row, = read_record(tmp_path, 0.2).trajectories
    assert row.slack == (0.0, 0.0, 0.0, 0.0) and row.solve_time == 0.0004 and row.ux == 0.5


def test_two_runs_started_in_the_same_second_get_two_folders(tmp_path):
    from uav_dmpc.storage.runs import new_run_dir
    folders = [new_run_dir('bringup', tmp_path) for _ in range(3)]
    assert len(set(folders)) == 3 and all(f.is_dir() for f in folders)
