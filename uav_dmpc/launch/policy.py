"""What bringup does when a child's process ends or hangs: pure decisions on given times.

The supervisor observes (exit codes, DONE reports, the monotonic clock) and acts (respawn, kill,
report); the rules between are here, so they are tested without processes or sleeps.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

EXIT_GRACE = 10.0  # s a child that reported DONE gets to exit before it is killed (DDS shutdown hang)
MAX_RESPAWNS = 3   # per agent: one that keeps dying is lost, not restarted forever
ON_AGENT_EXIT = ('continue', 'respawn', 'stop')


class Verdict(enum.Enum):
    FINISHED = 'finished'   # exit 0
    EXCUSED = 'excused'     # it had finished its run (DONE), then failed or hung in DDS shutdown: results complete
    RESPAWN = 'respawn'     # an agent died: started again from its last plan
    LOST = 'lost'           # an agent died: the swarm flies on without it (the run is degraded)
    FATAL = 'fatal'         # the run stops (exit 1)


@dataclass(frozen=True)
class ExitPolicy:
    on_agent_exit: str            # --on-agent-exit: continue | respawn | stop
    ticks: int                    # the run's last tick
    max_respawns: int = MAX_RESPAWNS
    grace: float = EXIT_GRACE

    def judge(self, code: int, finished: bool, flies_agents: bool, single_agent: bool, respawns: int,
              last_plan_tick: int | None) -> Verdict:
        """The verdict on a process that ended with ``code``.

        ``finished``: every node of it reported DONE; ``respawns``: how often it was respawned
        already; ``last_plan_tick``: the tick of its last plan bringup heard (None: none).
        """
        if code == 0:
            return Verdict.FINISHED
        if finished:
            return Verdict.EXCUSED
        if (self.on_agent_exit == 'respawn' and single_agent and last_plan_tick is not None
                and respawns < self.max_respawns and last_plan_tick < self.ticks):
            return Verdict.RESPAWN
        if self.on_agent_exit != 'stop' and flies_agents:
            return Verdict.LOST
        return Verdict.FATAL

    def hung(self, finished_at: float | None, now: float) -> bool:
        """A process still running ``grace`` after all its nodes reported DONE hangs in DDS shutdown."""
        return finished_at is not None and now - finished_at > self.grace

    def stragglers_due(self, leader_done: float | None, metrics_done: float | None, now: float) -> bool:
        """Once the leader and the metrics are done for ``grace``, a process that has not finished is lost."""
        return leader_done is not None and metrics_done is not None and now - max(leader_done, metrics_done) >= \
            self.grace
