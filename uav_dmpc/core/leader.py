"""The tracked UAV 0: the paper's constant-velocity flight (u = 0 in eq. 1), or its mission; its predicted horizon.

Without a command UAV 0 is the paper's leader exactly. A command (core.mission: a path, a stop,
a resume), scripted in the configuration or sent live, applies from the tick it is given for:
from then on UAV 0 flies its guidance law and its horizon is that law rolled out.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace

import numpy as np

from .mission import CRUISE, Command, Flight, Guidance, law, rollout, start_flight
from .model import INPUT_DIM, step, zero_input_prediction
from .plan import REFERENCE, Plan
from .scene import new_offsets, turn_limit


class Leader:
    def __init__(self, initial_state: np.ndarray, dt: float, horizon: int, guidance: Guidance | None = None,
                 commands: Iterable[Command] = (), offsets: Mapping[int, np.ndarray] | None = None,
                 frame: str = 'world') -> None:
        """UAV 0 from x_r(0), with its guidance (None: it flies itself) and its commands.

        ``offsets`` (p_ir) and ``frame`` (formation.frame): in the heading frame UAV 0 turns no tighter
        than keeps every slot within the speed band (core.scene.turn_limit), formation changes included.
        """
        self.state = np.asarray(initial_state, dtype=float).copy()
        self.dt = dt
        self.horizon = horizon
        self.guidance = guidance
        self.flight = Flight()
        self.commands = sorted(commands, key=lambda c: c.tick)   # scripted and live, applied at their tick
        self.applied: list[Command] = []
        self.offsets = {i: np.asarray(p, dtype=float) for i, p in (offsets or {}).items()}
        self.frame = frame
        self._limit_turn()

    def _limit_turn(self) -> None:
        if self.guidance is not None and self.frame == 'heading' and self.offsets:
            g = self.guidance
            self.guidance = replace(g, formation_turn=turn_limit(list(self.offsets.values()), g.cruise, g.speed))

    @property
    def paper(self) -> bool:
        """It flies the paper's leader (u = 0): no command has changed its flight."""
        return self.flight.mode == CRUISE and self.flight.velocity is None

    def command(self, command: Command) -> None:
        """A command for UAV 0, applied at the plan of its tick (a tick already planned: the next one)."""
        if self.guidance is None and command.kind in ('path', 'stop', 'resume'):
            raise ValueError('this leader has no guidance (it flies an external vehicle)')
        self.commands.append(command)
        self.commands.sort(key=lambda c: c.tick)

    def plan(self, tick: int) -> Plan:
        """x_r(0..Np|k), the reference the tracking UAVs receive at tick k."""
        while self.commands and self.commands[0].tick <= tick:
            command = self.commands.pop(0)
            self.flight = start_flight(self.flight, command, self.state)
            if command.formation is not None and self.offsets:
                self.offsets = new_offsets(self.offsets, command.formation)
                self._limit_turn()
            self.applied.append(replace(command, tick=tick))
        if self.paper or self.guidance is None:
            states, inputs = zero_input_prediction(self.state, self.horizon, self.dt), \
                np.zeros((self.horizon, INPUT_DIM))
        else:
            states, inputs = rollout(self.guidance, self.flight, self.state, self.horizon)
        return Plan(uav_id=0, tick=tick, states=states, inputs=inputs, status=REFERENCE, solver_status='reference')

    def advance(self) -> None:
        """x_r(k+1): eq. (1) under u(k) of its law (u = 0 for the paper's leader)."""
        u = np.zeros(INPUT_DIM)
        if self.guidance is not None:    # the paper's flight is the law's u = 0 too
            u, self.flight = law(self.guidance, self.flight, self.state)
        self.state = step(self.state, u, self.dt)
