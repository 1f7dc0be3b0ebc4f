# Copyright 2026 gesture_synth maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""When the player publishes joint_states: a fixed-rate schedule t0 + k / rate on any clock.

A timer's callbacks come late, early or in bursts on a loaded machine. The schedule stamps
each published pose with its scheduled time, not the callback's, so the stamps stay regular:
after a stall the obsolete ticks are skipped (not replayed) and the phase is kept; a second
callback within one tick publishes nothing; a callback up to half a period early publishes
the next tick, never the previous one again, so stamps strictly increase, across rate
changes too. A clock that goes back by more than a second (a simulated clock reset)
restarts the schedule's phase, and the stamps still go on after the last one given.
"""

from typing import Optional

import numpy as np

#: A clock jump back by more than this restarts the schedule [s].
RESTART_AFTER_BACK_S = 1.0


class TickSchedule:
    """The stamps of a fixed-rate stream, from the times its callbacks run at.

    Parameters
    ----------
    rate_hz : float
        Ticks per second.
    """

    def __init__(self, rate_hz: float):
        self.period = 1.0 / float(rate_hz)
        self._next_s: Optional[float] = None   # the next tick due [s]
        self._last_s: Optional[float] = None   # the last tick given [s]

    def set_rate(self, rate_hz: float) -> None:
        """Change the rate; the next tick is at the first call after (still increasing)."""
        self.period, self._next_s = 1.0 / float(rate_hz), None

    def tick(self, now_s: float) -> Optional[float]:
        """Return the stamp to publish at a callback at ``now_s`` [s], or None (not due)."""
        if self._next_s is None or now_s < self._next_s - RESTART_AFTER_BACK_S:
            self._next_s = now_s                       # start, or the clock went back
        if now_s < self._next_s - 0.5 * self.period:
            return None                                # a second call within one tick
        k = max(0.0, np.floor((now_s - self._next_s) / self.period))
        t = self._next_s + self.period * k             # the latest due tick, phase kept
        if self._last_s is not None and t <= self._last_s:
            t = self._last_s + self.period             # (after a rate change)
        self._next_s, self._last_s = t + self.period, t
        return float(t)
