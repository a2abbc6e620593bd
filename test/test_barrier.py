"""The tick barrier of the leader, the metrics and the world, on a given clock (core.barrier)."""
from uav_dmpc.core.barrier import TickBarrier
from uav_dmpc.core.liveness import Liveness


def test_a_tick_is_in_once_every_live_uav_sent_it_and_a_duplicate_changes_nothing():
    barrier: TickBarrier[str] = TickBarrier(Liveness((1, 2, 3), 1.0))
    assert barrier.add(4, 1, 'a') and barrier.add(4, 2, 'b')
    assert not barrier.complete(4) and barrier.behind(4) == [3]
    assert not barrier.add(4, 2, 'again') and barrier.items[4][2] == 'b'
    assert barrier.add(4, 3, 'c') and barrier.complete(4)
    assert barrier.add(6, 1, 'd') and barrier.newest == 6 and barrier.pending() == [4, 6]
    assert barrier.take(4) == {1: 'a', 2: 'b', 3: 'c'} and barrier.pending() == [6]


def test_a_silent_uav_is_lost_after_the_limit_and_the_tick_goes_on_without_it():
    barrier: TickBarrier[None] = TickBarrier(Liveness((1, 2), 1.0))
    barrier.add(0, 1, None)
    # looked at every 0.4 s (a node that did not look for half the limit restarts the clocks: core.liveness)
    assert barrier.lose_behind(10.0, 0) == []          # behind from t = 10 s
    assert barrier.lose_behind(10.4, 0) == [] and barrier.lose_behind(10.8, 0) == []
    assert barrier.lose_behind(11.1, 0) == [2]         # silent for more than 1 s
    assert barrier.complete(0) and barrier.liveness.lost == {2: 0}


def test_a_dead_uav_is_lost_as_soon_as_it_is_behind_and_a_late_item_stops_the_clock():
    barrier: TickBarrier[None] = TickBarrier(Liveness((1, 2, 3), 30.0))
    barrier.liveness.died(3, 'exit code 3')
    barrier.add(5, 1, None)
    barrier.add(5, 3, None)                            # its last plan, after the news: not lost for tick 5
    assert barrier.lose_behind(0.0, 5) == []           # uav2 is behind, not dead: waited for
    assert barrier.lose_behind(0.0, 6) == [3]          # uav3 owes tick 6 and is dead: lost at once
    for t in range(1, 30):
        assert barrier.lose_behind(float(t), 5) == []  # uav2's clock runs (30 s at --rate max) ...
    barrier.add(5, 2, None)                            # ... until its plan comes
    assert barrier.complete(5) and barrier.lose_behind(31.0, 5) == []
