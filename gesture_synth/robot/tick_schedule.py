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

The phase is the first callback's, which a node's start delays by a random part of a tick
(player_node's later callbacks came 9.3 ms before to 11.5 ms after their stamps at 50 Hz,
fixed per start, six starts), so a driver that moves on arrival would be off by that. With
``lock_window_s`` the schedule follows its timer's phase: after each window, if the
earliest callback of it came more than :data:`PHASE_TOLERANCE_S` off its stamp, the grid
moves by that much at the next tick (from -1/2 to +1 period: no two stamps closer than half
a period, none replayed). The earliest is the timer's own phase; later ones are load, which
the schedule does not follow. ``take_offsets`` says how far off the callbacks came. (A
trajectory's onset sets no phase: a stream that carries the pose of every stamp is on time
at any phase, and a tick on the onset would carry the still unmoved pose.)
"""

from collections import deque
from typing import Optional

import numpy as np

#: A clock jump back by more than this restarts the schedule [s].
RESTART_AFTER_BACK_S = 1.0
#: A locked schedule moves its phase only when its callbacks are this far off it [s].
PHASE_TOLERANCE_S = 0.001
#: The player's window: its schedule follows its timer's phase about once a second [s].
LOCK_WINDOW_S = 1.0
#: The callback offsets kept for :meth:`TickSchedule.take_offsets` (the last ones).
OFFSETS_KEPT = 1000


class TickSchedule:
    """The stamps of a fixed-rate stream, from the times its callbacks run at.

    Parameters
    ----------
    rate_hz : float
        Ticks per second.
    lock_window_s : float, optional
        Follow the callbacks' phase, judged over windows this long [s] (default: keep the
        first callback's phase).
    """

    def __init__(self, rate_hz: float, lock_window_s: Optional[float] = None):
        self.period = 1.0 / float(rate_hz)
        self.lock_window_s = lock_window_s
        self._next_s: Optional[float] = None   # the next tick due [s]
        self._last_s: Optional[float] = None   # the last tick given [s]
        self._window = None                    # (first stamp, earliest now - stamp) [s]
        self.phase_moves = 0                   # how often the phase followed the timer
        self._offsets = deque(maxlen=OFFSETS_KEPT)  # now - stamp of the ticks given [s]

    def set_rate(self, rate_hz: float) -> None:
        """Change the rate; the next tick is at the first call after (still increasing)."""
        self.period, self._next_s, self._window = 1.0 / float(rate_hz), None, None

    def tick(self, now_s: float) -> Optional[float]:
        """Return the stamp to publish at a callback at ``now_s`` [s], or None (not due)."""
        fresh = self._next_s is None or now_s < self._next_s - RESTART_AFTER_BACK_S
        if fresh:
            self._next_s, self._window = now_s, None   # start, or the clock went back
        if now_s < self._next_s - 0.5 * self.period:
            return None                                # a second call within one tick
        k = max(0.0, np.floor((now_s - self._next_s) / self.period))
        t = self._next_s + self.period * k             # the latest due tick, phase kept
        if self._last_s is not None and t <= self._last_s:
            t = self._last_s + self.period             # (after a rate change)
        move = self._phase_move(np.inf if fresh else now_s - t, t)  # (a start: on time)
        self._offsets.append(now_s - t)
        self._next_s, self._last_s = t + self.period + move, t
        return float(t)

    def take_offsets(self) -> np.ndarray:
        """Return (and forget) how late each tick's callback came after its stamp [s]."""
        out = np.array(self._offsets, dtype=float)
        self._offsets.clear()
        return out

    def report(self) -> dict:
        """Return the diagnostics values: phase moves, and the offsets since the last report.

        ``tick_offset_median_ms`` and ``tick_offset_max_ms``: publish time - stamp of the
        ticks given since (none if no tick was).
        """
        out = {'phase_moves': self.phase_moves}
        offsets = self.take_offsets()
        if len(offsets):
            out['tick_offset_median_ms'] = f'{1e3 * float(np.median(offsets)):.2f}'
            out['tick_offset_max_ms'] = f'{1e3 * float(np.max(offsets)):.2f}'
        return out

    def _phase_move(self, late: float, t: float) -> float:
        """Return how far the grid moves after the tick t given ``late`` [s] (0: stays)."""
        if self.lock_window_s is None:
            return 0.0
        if self._window is None:
            self._window = (t, late)
            return 0.0
        first, earliest = self._window[0], min(self._window[1], late)
        if t - first < self.lock_window_s:
            self._window = (first, earliest)
            return 0.0
        self._window = None
        move = float(np.clip(earliest, -0.5 * self.period, self.period))
        if abs(move) <= PHASE_TOLERANCE_S:
            return 0.0
        self.phase_moves += 1
        return move
