"""What UAV i assumes of its neighbours at tick k (eq. 8), from the plans it has received."""
from .model import assumed_trajectory, zero_input_prediction


class NeighbourBook:
    """The newest plan received from each neighbour, and eq. (8) applied to it."""

    def __init__(self, initial_states, dt, horizon):
        self.dt = dt
        # At k = 0 there is no plan: the zero-input prediction from x_j(0) stands for one of tick -1.
        self._latest = {j: (-1, zero_input_prediction(x0, horizon, dt)) for j, x0 in initial_states.items()}
        self._initial = {j: True for j in initial_states}

    @property
    def ids(self):
        return tuple(sorted(self._latest))

    def receive(self, uav_id, tick, states):
        if tick >= self._latest[uav_id][0]:
            self._latest[uav_id] = (tick, states)
            self._initial[uav_id] = False

    def has(self, uav_id, tick):
        return self._latest[uav_id][0] >= tick

    def assumed(self, uav_id, tick):
        """x^_j(0..Np|k) and whether it had to be extrapolated (no plan of tick k-1)."""
        have, states = self._latest[uav_id]
        if self._initial[uav_id]:
            # the k = 0 zero-input prediction; at k > 0 it is extrapolated, which counts as late
            shifts = tick
            late = tick > 0
            out = states
            for _ in range(shifts):
                out = assumed_trajectory(out, self.dt)
            return out, late
        shifts = tick - have
        return assumed_trajectory(states, self.dt, shifts=max(shifts, 1)), shifts > 1
