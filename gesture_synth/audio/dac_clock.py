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

"""When each frame of an output stream reaches the DAC, on the wall clock.

An output stream's frames are written one after another, so frame k is heard at
``anchor + k / rate``: one number, the anchor, places the whole stream. Each callback of the
stream gives an estimate of it: PortAudio's ``outputBufferDacTime`` of the block's first
frame, on the stream's clock, mapped to the wall clock. Both halves of that estimate are
noisy: the wall clock is read when the (Python) callback runs, a GIL wait after PortAudio took
``currentTime``, so ``wall - currentTime`` is only ever too large (the smallest one seen is
the offset between the clocks); and the device's delay estimate moves in steps (±2 ms here,
PulseAudio through ALSA). The anchor is therefore the median of the recent estimates, and a
run of estimates that all disagree with it (the stream stalled or underran: frames no longer
map to time as before) starts the estimate afresh. No ROS here.
"""

from collections import deque
from statistics import median

#: Callbacks whose estimates the anchor is the median of (~0.5 s of 10 ms blocks).
WINDOW = 48
#: Estimates this far from the anchor [s] disagree with it ...
JUMP_S = 0.010
#: ... and this many in a row restart it (a single one is noise).
JUMP_RUN = 4


class DacClock:
    """The wall time [s] at which each frame of one output stream is heard.

    ``observe`` once per callback (frame index of the block's first frame, and the times the
    callback was given); ``frame_time`` / ``frame_at`` convert between frame indices and wall
    time once an estimate exists. ``reset`` after an underflow or a restart of the stream.
    """

    def __init__(self, sample_rate: int, *, window: int = WINDOW):
        if sample_rate <= 0:
            raise ValueError(f'sample_rate={sample_rate} must be > 0 Hz')
        self.rate = int(sample_rate)
        self._anchors = deque(maxlen=int(window))
        self._latencies = deque(maxlen=int(window))
        self._offset = None          # smallest wall - stream time seen [s]
        self._disagree = []          # the current run of disagreeing estimates [s]
        self._since = None           # wall time of the first callback the anchor holds for
        self._last = None            # wall time of the last callback
        self.anchor = None           # wall time of frame 0 [s]

    def reset(self) -> None:
        """Forget the estimates: the frames no longer map to the time they did."""
        self._anchors.clear()
        self._disagree = []
        self._since = None
        self.anchor = None

    def observe(self, frame_index: int, wall_s: float, current_s: float, dac_s: float,
                reported_latency_s: float) -> None:
        """Take one callback's times: frame ``frame_index`` reaches the DAC at ``dac_s``.

        ``current_s`` and ``dac_s`` are on the stream's clock (PortAudio's ``currentTime``
        and ``outputBufferDacTime``), ``wall_s`` is the wall clock read in the callback. A
        host API that gives no times (both 0) is placed by ``reported_latency_s`` instead.
        """
        if current_s > 0.0 and dac_s >= current_s:
            offset = wall_s - current_s
            if self._offset is None or offset < self._offset:
                self._offset = offset
            latency = dac_s - current_s
            dac_wall = dac_s + self._offset
        else:
            latency = reported_latency_s
            dac_wall = wall_s + reported_latency_s
        self._latencies.append(latency)
        self._last = wall_s
        self._take(dac_wall - frame_index / self.rate, wall_s)

    def _take(self, anchor_s: float, wall_s: float) -> None:
        if self.anchor is not None and abs(anchor_s - self.anchor) > JUMP_S:
            self._disagree.append((anchor_s, wall_s))
            if len(self._disagree) < JUMP_RUN:
                return
            self._anchors.clear()
            self._anchors.extend(a for a, _ in self._disagree)
            self._since = self._disagree[0][1]
        else:
            self._anchors.append(anchor_s)
            if self._since is None:
                self._since = wall_s
        self._disagree = []
        self.anchor = median(self._anchors)

    @property
    def stable_s(self) -> float:
        """How long [s] the callbacks have agreed with the anchor (0 before any).

        Callbacks that fill the buffer before a stream really runs come all at once, so
        their agreement lasts no time: a stream whose clock is stable for a few blocks plays.
        """
        if self._since is None or self._last is None:
            return 0.0
        return self._last - self._since

    @property
    def latency_s(self) -> float:
        """Median time from a callback to the DAC of its first frame [s]; None before any."""
        return median(self._latencies) if self._latencies else None

    def frame_time(self, frame_index: float) -> float:
        """Return the wall time [s] at which frame ``frame_index`` is heard (None: no estimate)."""
        if self.anchor is None:
            return None
        return self.anchor + frame_index / self.rate

    def frame_at(self, wall_s: float) -> float:
        """Return the (fractional) frame index heard at ``wall_s`` (None: no estimate)."""
        if self.anchor is None:
            return None
        return (wall_s - self.anchor) * self.rate
