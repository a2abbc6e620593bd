"""core.ticks: an agent's tick rules driven by hand, a fake view and a clock of numbers (no rclpy, no sleeps)."""
import numpy as np
import pytest

from uav_dmpc.core.ticks import AgentTicks, Coast, LeaderPlan, Solve, TickClock, Wait

DT = 0.2
EPOCH = 1_000_000_000_000


class View:
    """What the agent node holds, as the rules ask for it."""

    def __init__(self):
        self.plans = {}         # neighbour -> ticks of its plans in
        self.neighbours = (6, 10)
        self.odometry = set()   # ticks whose report came
        self.world = -1
        self.taken_back = []
        self.commands = 0       # live commands heard

    def take_back(self, tick):
        self.taken_back.append(tick)

    def missing_plans(self, tick):
        return [j for j in self.neighbours if tick - 1 not in self.plans.get(j, set()) and tick > 0]

    def has_odometry(self, tick):
        return tick in self.odometry

    def world_tick(self):
        return self.world

    def commands_heard(self):
        return self.commands


def rules(rate='realtime', lockstep=True, next_tick=0):
    return AgentTicks(DT, 100, rate, lockstep, deadline=0.5, catch_up=2, odometry_patience=30.0, next_tick=next_tick)


def lead(ticks, k, arrived):
    ticks.leader_plan(k, LeaderPlan(np.zeros((6, 6)), arrived, EPOCH + round(k * DT * 1e9)))


def walk(ticks, view, now, now_ns, deadline_passed=False):
    """Every step the rules give now, each done as the node does it."""
    out = []
    for step in ticks.steps(lambda: now, lambda: now_ns, deadline_passed, view):
        out.append(step)
        if isinstance(step, Coast):
            ticks.coasted_to(step.to)
        elif isinstance(step, Solve):
            ticks.solved(step.tick)
    return out


def at(k, into=0.0):
    """The run's time ``into`` seconds after tick k began."""
    return EPOCH + round((k + into) * DT * 1e9)


def test_the_tick_clock_is_epoch_plus_k_dt_both_ways():
    clock = TickClock.from_stamp(DT, 7, EPOCH + 1_400_000_000)
    assert clock.epoch_ns == EPOCH and clock.stamp_ns(7) == EPOCH + 1_400_000_000 and clock.period_ns == 200_000_000
    assert clock.tick_of(clock.stamp_ns(123)) == 123 and clock.tick_of(clock.stamp_ns(3) + 1000) is None
    assert clock.ticks_behind(at(12, 0.99), 10) == 2 and clock.ticks_behind(at(9), 10) == -1


def test_a_tick_with_everything_in_is_solved_and_the_next_one_waited_for():
    ticks, view = rules(), View()
    view.odometry = {0}
    lead(ticks, 0, arrived=5.0)
    assert walk(ticks, view, 5.0, at(0, 0.1)) == [Solve(0, give_up=False)]
    assert ticks.next_tick == 1 and view.taken_back == [0]      # rejoined neighbours taken back before it
    assert walk(ticks, view, 5.1, at(0, 0.5)) == []             # no leader plan of tick 1 yet


def test_a_late_neighbour_plan_arms_the_deadline_once_and_at_it_the_tick_is_solved_without_it():
    ticks, view = rules(), View()
    view.odometry = {0, 1}
    view.plans = {6: {0}, 10: {0}}
    lead(ticks, 0, 5.0)
    walk(ticks, view, 5.0, at(0, 0.1))
    view.plans = {6: {0}}                                       # 10's plan of tick 0 never comes
    lead(ticks, 1, arrived=5.2)
    assert walk(ticks, view, 5.2, at(1, 0.01)) == [Wait(5.2 + 0.5 * DT)]    # run.deadline: 0.5 dt after the leader
    assert walk(ticks, view, 5.25, at(1, 0.2)) == []            # armed already: no second timer
    assert walk(ticks, view, 5.3, at(1, 0.5), deadline_passed=True) == [Solve(1, give_up=True)]
    assert ticks.armed is None


def test_at_max_rate_a_late_plan_is_waited_for_without_a_deadline():
    ticks, view = rules('max'), View()
    view.odometry = {0, 1}
    lead(ticks, 0, 5.0)
    walk(ticks, view, 5.0, at(0))
    lead(ticks, 1, 5.2)
    assert walk(ticks, view, 60.0, at(300)) == []               # a minute later, far behind the wall clock: waits
    view.plans = {6: {0}, 10: {0}}
    assert walk(ticks, view, 60.1, at(300)) == [Solve(1, give_up=False)]


def test_behind_the_clock_the_missed_ticks_are_coasted_and_the_current_one_solved():
    ticks, view = rules(), View()
    view.odometry = set(range(20))
    view.plans = {6: set(range(20)), 10: set(range(20))}
    lead(ticks, 0, 5.0)
    steps = walk(ticks, view, 7.05, at(10, 0.25))               # tick 0 arrived 10 ticks late (a frozen agent)
    assert steps == [Coast(10, '10 ticks behind the clock')]    # the leader's plan of 10 is not here yet: wait
    assert ticks.coasted == set(range(10)) and ticks.next_tick == 10 and not ticks.leader
    lead(ticks, 10, 7.1)
    assert walk(ticks, view, 7.1, at(10, 0.5)) == [Solve(10, give_up=False)]
    lead(ticks, 11, 7.2)
    assert walk(ticks, view, 7.2, at(11, 0.3)) == [Solve(11, give_up=False)]   # one tick behind is not behind


def test_a_leader_or_a_world_ahead_of_a_respawned_agent_is_followed_by_coasting():
    ticks, view = rules('max', next_tick=20), View()
    view.plans = {6: set(range(40)), 10: set(range(40))}
    view.odometry = set(range(40))
    lead(ticks, 24, 5.0)
    lead(ticks, 25, 5.1)
    steps = walk(ticks, view, 5.2, at(25))
    assert steps[0] == Coast(24, 'the leader is at tick 24')
    assert steps[1:] == [Solve(24, give_up=False), Solve(25, give_up=False)]
    ticks, view.world = rules('max', next_tick=30), 33          # the world flew its vehicle on without it
    lead(ticks, 30, 6.0)
    assert walk(ticks, view, 6.0, at(30)) == [Coast(33, 'the world has flown its vehicle to tick 33')]
    assert ticks.coasted == {30, 31, 32}


@pytest.mark.parametrize('rate', ['max', 'realtime'])
def test_the_worlds_odometry_is_waited_for_then_given_up_on(rate):
    ticks, view = rules(rate), View()
    lead(ticks, 0, 5.0)
    assert walk(ticks, view, 5.0, at(0, 0.1)) == ([Wait(5.0 + 0.5 * DT)] if rate == 'realtime' else [])
    if rate == 'max':
        assert walk(ticks, view, 30.0, at(0)) == []             # 25 s: a slow world, not a dead one
        assert walk(ticks, view, 35.5, at(0)) == [Solve(0, give_up=True)]   # 30.5 s > odometry_patience
    else:
        assert walk(ticks, view, 5.1, at(0, 0.5), deadline_passed=True) == [Solve(0, give_up=True)]


def test_an_external_vehicle_is_not_waited_for():
    ticks, view = rules('realtime', lockstep=False), View()
    lead(ticks, 0, 5.0)
    assert walk(ticks, view, 5.0, at(0, 0.1)) == [Solve(0, give_up=False)]  # its nearest report is flown to the tick


def test_a_tick_waits_for_the_live_commands_its_leader_plan_counts_and_solves_once_they_came():
    ticks, view = rules('max', lockstep=False), View()
    view.neighbours = ()
    ticks.leader_plan(0, LeaderPlan(np.zeros((6, 6)), 0.0, EPOCH, commands=1))
    assert list(ticks.steps(lambda: 0.0, lambda: EPOCH, False, view)) == []     # the command is on its way
    view.commands = 1
    assert next(ticks.steps(lambda: 0.0, lambda: EPOCH, False, view)) == Solve(0, False)
