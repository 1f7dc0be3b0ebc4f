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

"""Timed audio chunks onto an output stream: each heard at its time, silence between.

What the loudspeaker node does between the ``audio`` topic and the sound card, without ROS.
A chunk arrives with the wall time its first sample is to be heard (its stamp plus the
playout delay). The output stream asks for one block after another; a
:class:`~gesture_synth.audio.dac_clock.DacClock` says at which wall time each frame of the
stream is heard, so every chunk lands on the frame heard at its time. Frames no chunk covers
are silence. A chunk that starts within ``tolerance_s`` of where the previous one ended
joins it sample for sample (a stream of chunks plays without a click although the clock's
estimate moves); one whose first frame is already written (more than ``tolerance_s`` late)
is dropped whole, never played late: late sound would be out of step with the arms. So is
one that overlaps another (two streams on one topic), one too far ahead
(``max_ahead_s``) and one for which the queue has no room (``max_queued_s`` of audio): the
queue's memory is bounded whatever the stamps claim. Thread-safe: chunks are pushed by one
thread while the stream's callback renders in another.
"""

from bisect import bisect_right
from dataclasses import dataclass, field
import threading

import numpy as np

#: A chunk may start this much after the one before ends, or this much late, and still join
#: it or be played [s] (a fraction of a 50 Hz joint_states tick).
TOLERANCE_S = 0.002
#: A chunk that joins the one before stays within this of where the clock puts it [s]; further
#: (the device's clock drifted from the wall clock's) it is placed by the clock.
RESYNC_S = 0.010
#: A chunk may start at most this long after now [s].
MAX_AHEAD_S = 30.0
#: Audio the queue holds at most [s].
MAX_QUEUED_S = 60.0
#: Why a chunk is dropped (the keys of :attr:`PlayoutQueue.dropped`).
DROP_REASONS = ('late', 'overlap', 'ahead', 'full')


@dataclass
class _Chunk:
    start_s: float            # wall time its first sample is heard [s]
    samples: np.ndarray       # [shape=(n,), float32]
    end_s: float              # start_s + n / rate [s]
    first: int = None         # frame index of its first sample, once placed
    played: int = 0           # samples written


@dataclass
class PlayoutStats:
    """What a :class:`PlayoutQueue` did so far (counts of chunks and frames)."""

    pushed: int = 0
    played: int = 0
    dropped: dict = field(default_factory=lambda: dict.fromkeys(DROP_REASONS, 0))
    sound_frames: int = 0
    silent_frames: int = 0


class PlayoutQueue:
    """Timed chunks in (:meth:`push`), blocks of the output stream out (:meth:`render`)."""

    def __init__(self, clock, *, tolerance_s: float = TOLERANCE_S,
                 max_ahead_s: float = MAX_AHEAD_S, max_queued_s: float = MAX_QUEUED_S):
        self.clock = clock
        self.rate = clock.rate
        self.tolerance_s = float(tolerance_s)
        self.max_ahead_s = float(max_ahead_s)
        self.max_queued = int(max_queued_s * self.rate)
        self.stats = PlayoutStats()
        self._chunks = []             # not yet fully written, sorted by start_s
        self._queued = 0              # samples in _chunks
        self._head = 0                # frame index of the next frame to write
        self._last = None             # (end frame, start_s, end_s) of the chunk written last
        self._lock = threading.Lock()

    def push(self, start_s: float, samples: np.ndarray, now_s: float) -> str:
        """Queue mono samples to be heard from ``start_s`` [s]; return '' or why dropped.

        ``now_s`` is the wall time now (a chunk more than ``max_ahead_s`` ahead of it is
        dropped); the reasons are :data:`DROP_REASONS`.
        """
        samples = np.asarray(samples, dtype=np.float32).reshape(-1)
        chunk = _Chunk(float(start_s), samples, float(start_s) + len(samples) / self.rate)
        with self._lock:
            self.stats.pushed += 1
            reason = self._refusal(chunk, now_s)
            if reason:
                self.stats.dropped[reason] += 1
                return reason
            self._chunks.insert(bisect_right([c.start_s for c in self._chunks],
                                             chunk.start_s), chunk)
            self._queued += len(samples)
            return ''

    def _refusal(self, chunk: _Chunk, now_s: float) -> str:
        if chunk.start_s > now_s + self.max_ahead_s:
            return 'ahead'
        head_s = self.clock.frame_time(self._head)
        if len(chunk.samples) == 0 or (head_s is not None and chunk.end_s <= head_s):
            return 'late'
        tol = self.tolerance_s
        if any(c.start_s < chunk.end_s - tol and chunk.start_s < c.end_s - tol
               for c in self._chunks):
            return 'overlap'
        if self._last is not None and chunk.start_s < self._last[2] - tol \
                and chunk.end_s > self._last[1] + tol:
            return 'overlap'
        if self._queued + len(chunk.samples) > self.max_queued:
            return 'full'
        return ''

    def render(self, out: np.ndarray, first_frame: int) -> None:
        """Fill ``out`` [shape=(n,) or (n, 1)] with frames ``first_frame`` ... of the stream.

        Frames are written in order, each exactly once: call with ``first_frame`` = the
        previous call's first frame + its length (or after :meth:`restart`).
        """
        block = out.reshape(-1)
        n = len(block)
        with self._lock:
            self._head = int(first_frame)
            pos = 0
            while pos < n and self._chunks:
                chunk = self._chunks[0]
                if chunk.first is None and not self._place(chunk, self._head + pos):
                    self._drop_head('late')
                    continue
                offset = chunk.first + chunk.played - self._head
                if offset >= n:
                    break
                block[pos:offset] = 0.0
                self.stats.silent_frames += max(0, offset - pos)
                pos = max(pos, offset)
                take = min(n - pos, len(chunk.samples) - chunk.played)
                block[pos:pos + take] = chunk.samples[chunk.played:chunk.played + take]
                chunk.played += take
                pos += take
                self.stats.sound_frames += take
                if chunk.played == len(chunk.samples):
                    self._finish_head()
            block[pos:] = 0.0
            self.stats.silent_frames += n - pos
            self._head += n

    def _place(self, chunk: _Chunk, head: int) -> bool:
        """Give ``chunk`` its first frame (not before ``head``); False if it is too late."""
        tol = self.tolerance_s * self.rate
        at = self.clock.frame_at(chunk.start_s)
        if at is None:
            return False
        first = int(round(at))
        last = self._last
        if last is not None and last[0] == head and abs(chunk.start_s - last[2]) * self.rate \
                <= tol and abs(first - head) <= RESYNC_S * self.rate:
            chunk.first = head                     # joins the chunk before, sample for sample
            return True
        if first < head:
            if head - first > tol:
                return False
            first = head
        chunk.first = first
        return True

    def _drop_head(self, reason: str) -> None:
        chunk = self._chunks.pop(0)
        self._queued -= len(chunk.samples)
        self.stats.dropped[reason] += 1

    def _finish_head(self) -> None:
        chunk = self._chunks.pop(0)
        self._queued -= len(chunk.samples)
        self._last = (chunk.first + len(chunk.samples), chunk.start_s, chunk.end_s)
        self.stats.played += 1

    def restart(self) -> None:
        """Forget where chunks were placed (the stream restarted or underran)."""
        with self._lock:
            self._last = None
            for chunk in self._chunks:
                if chunk.played == 0:
                    chunk.first = None

    def queued_s(self) -> float:
        """Audio waiting to be heard [s]."""
        with self._lock:
            return self._queued / self.rate


#: An unstamped chunk arriving within this of where the one before ends continues it [s].
ARRIVAL_JOIN_S = 0.1


class ArrivalStamper:
    """Times for chunks without a stamp (plain AudioData): on arrival, but back to back.

    Chunks of a stream arrive in bursts (a capture node's buffer, the transport): stamped
    each on its own arrival they would overlap one another and be dropped. A chunk that
    arrives before, or within ``join_s`` after, the end of the one before is placed right
    after it; one that comes later starts a new stream at its arrival.
    """

    def __init__(self, rate: int, join_s: float = ARRIVAL_JOIN_S):
        self.rate = int(rate)
        self.join_s = float(join_s)
        self._next_s = None

    def stamp(self, now_s: float, n_samples: int) -> float:
        """Return the start time [s] of a chunk of ``n_samples`` that arrived at ``now_s``."""
        start = now_s
        if self._next_s is not None and now_s - self._next_s <= self.join_s:
            start = self._next_s
        self._next_s = start + n_samples / self.rate
        return start


class DropReport:
    """A warning whenever more chunks were dropped than at the last one (none in between).

    The queue drops silently (from the stream's thread); the node asks :meth:`check` now
    and then and logs what it returns, so that no drop goes unsaid.
    """

    def __init__(self):
        self.seen = 0               # drops already warned about

    def check(self, stats: PlayoutStats, delay_s: float, measured_s: float,
              reported_s: float) -> str:
        """Return a warning if chunks were dropped since the last one, else ''.

        ``delay_s`` is the playout delay (+ lag) [s]; the output latency in the text is the
        measured one (``measured_s``, None before a measurement), else the device's
        ``reported_s`` [s].
        """
        total = sum(stats.dropped.values())
        if total <= self.seen:
            return ''
        self.seen = total
        latency = measured_s or reported_s
        counts = ', '.join(f'{v} {k}' for k, v in stats.dropped.items() if v)
        return (f'dropped audio chunks ({counts} so far): a late one came after its '
                f'time at the loudspeaker (playout_delay_s={delay_s:g} s must '
                f'exceed the arrival delay plus the output latency, '
                f'{latency * 1e3:.0f} ms); an overlapping one repeats audio already '
                'queued (two sources on one topic?)')
