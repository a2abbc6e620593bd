"""core.liveness: who a node still waits for, on an injected clock (no processes, no sleeps)."""
import dataclasses

from uav_dmpc.core.config import load_config
from uav_dmpc.core.liveness import Liveness, silence_limit


def test_a_uav_behind_is_lost_after_the_silence_limit_from_the_tick_it_fell_behind_and_a_plan_stops_the_clock():
    live = Liveness((1, 2, 3), timeout=1.0)
    assert live.newly_lost(0.0, [2], 10) == []
    assert live.newly_lost(0.4, [2], 11) == []
    live.heard(2)                                   # a plan: it is making progress
    assert live.newly_lost(0.8, [2], 12) == []      # its clock starts again at 0.8
    assert live.newly_lost(1.2, [2], 12) == [] and live.newly_lost(1.6, [2], 12) == []
    assert live.newly_lost(1.9, [2], 13) == [2]
    assert live.lost == {2: 12} and live.alive() == (1, 3)
    assert live.events == [(12, 2, 'lost', 'behind, silent for more than 1 s')]
    assert live.rejoin(2, 20) and live.alive() == (1, 2, 3) and not live.rejoin(2, 21)


def test_a_uav_whose_process_died_is_lost_once_behind_not_before_and_not_after_the_limit():
    live = Liveness((1, 2, 3), timeout=30.0)
    live.died(3, 'exit code 3')
    live.died(9, 'exit code 1')                     # not one of this node's: ignored
    assert live.newly_lost(0.0, [], 19) == []       # its last plans are still coming: not behind yet
    assert live.newly_lost(0.1, [1, 3], 20) == [3]  # behind: lost now, from this tick
    assert live.lost == {3: 20} and live.why(3) == 'its process died (exit code 3)'
    assert live.newly_lost(0.2, [1], 20) == []      # 1 is only slow
    assert live.rejoin(3, 40) and live.dead == {}   # respawned: it may die again, and silence counts again


def test_a_node_that_was_itself_paused_restarts_the_clocks_but_still_loses_a_dead_uav():
    live = Liveness((1, 2), timeout=1.0)
    assert live.newly_lost(0.0, [1, 2], 5) == []
    live.died(2, 'exit code -9')
    assert live.newly_lost(3.0, [1, 2], 5) == [2]   # paused 3 s: 1's silence is not known, 2's death is
    assert live.newly_lost(3.4, [1], 5) == [] and live.newly_lost(3.8, [1], 5) == []
    assert live.newly_lost(4.1, [1], 5) == [1]      # silent for 1.1 s since the node woke


def test_at_max_rate_the_silence_limit_is_the_stall_timeout_and_in_real_time_the_neighbour_timeout(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert silence_limit(cfg, 'realtime') == cfg.neighbour_timeout == 1.0
    assert silence_limit(cfg, 'max') == cfg.stall_timeout == 30.0
    slow = dataclasses.replace(cfg, stall_timeout=5.0)
    live = Liveness((1,), silence_limit(slow, 'max'))
    assert [live.newly_lost(t, [1], 7) for t in (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)] == [[]] * 6   # 5 s: slow, waited for
    assert live.newly_lost(5.5, [1], 7) == [1]
