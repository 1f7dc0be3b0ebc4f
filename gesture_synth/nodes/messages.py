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

"""The prosody topics' wire layout (standard std_msgs only) and their conversions.

``prosody_labels`` (``std_msgs/Int32MultiArray``), one message per processed audio chunk::

    layout.data_offset = 3        # the first 3 elements are a header, not labels
    layout.dim = [MultiArrayDimension(label='frame', size=n, stride=n)]
    data[0]    = index of the first frame in this message (frame k covers the speech
                 from k * 25 ms after the stream start)
    data[1:3]  = stream start stamp (sec, nanosec): header stamp of the stream's first
                 audio sample
    data[3:]   = n prosodic-unit labels (eq. 5), one per 25 ms frame, consecutive

A message with n = 0 labels marks the end of the stream: the decoder commits what it holds.
Consecutive messages of a stream continue each other's frame indices; a jump is a gap.

``rhythm_envelope`` (``std_msgs/Float64MultiArray``; float64 so that indices and stamps are
exact)::

    layout.data_offset = 3
    layout.dim = [MultiArrayDimension(label='sample', size=n, stride=n)]
    data[0]    = index of the first envelope sample (sample j is at j / rate after the start)
    data[1]    = rate [Hz] of the envelope (80)
    data[2]    = stream start stamp [s]
    data[3:]   = n samples of the 700-1300 Hz rhythm envelope (eq. 8's input)
"""

from dataclasses import dataclass

import numpy as np
from std_msgs.msg import (Float64MultiArray, Int32MultiArray, MultiArrayDimension,
                          MultiArrayLayout)

from ..errors import ParameterError

#: Header elements in front of the payload of both messages.
HEADER = 3
#: Two stream starts closer than this [s] are the same stream.
SAME_START_S = 1e-6


@dataclass
class LabelChunk:
    """The content of one ``prosody_labels`` message."""

    first: int               # index of the first frame
    start_s: float           # stream start stamp [s]
    labels: np.ndarray       # [shape=(n,), int]

    @property
    def end(self) -> bool:
        """True for the end-of-stream marker (no labels)."""
        return len(self.labels) == 0


@dataclass
class EnvelopeChunk:
    """The content of one ``rhythm_envelope`` message."""

    first: int               # index of the first sample
    rate: float              # [Hz]
    start_s: float           # stream start stamp [s]
    samples: np.ndarray      # [shape=(n,), float]


def _layout(label: str, n: int) -> MultiArrayLayout:
    return MultiArrayLayout(dim=[MultiArrayDimension(label=label, size=n, stride=n)],
                            data_offset=HEADER)


def labels_to_msg(first: int, start_s: float, labels) -> Int32MultiArray:
    """Pack frame labels (first frame index ``first``) of the stream started at start_s."""
    labels = [int(v) for v in labels]
    ns = int(round(start_s * 1e9))
    msg = Int32MultiArray(layout=_layout('frame', len(labels)))
    msg.data = [int(first), ns // 1_000_000_000, ns % 1_000_000_000] + labels
    return msg


def msg_to_labels(msg: Int32MultiArray) -> LabelChunk:
    """Unpack a ``prosody_labels`` message; ParameterError if it is not in the layout."""
    data = np.asarray(msg.data, dtype=np.int64)
    if msg.layout.data_offset != HEADER or len(data) < HEADER or data[0] < 0:
        raise ParameterError(f'prosody_labels message has data_offset '
                             f'{msg.layout.data_offset} and {len(data)} elements; expected '
                             f'data_offset {HEADER} and [first_frame >= 0, sec, nanosec, '
                             'labels...] (see gesture_synth.nodes.messages).')
    return LabelChunk(int(data[0]), float(data[1]) + 1e-9 * float(data[2]), data[HEADER:])


def envelope_to_msg(first: int, rate: float, start_s: float, samples) -> Float64MultiArray:
    """Pack rhythm envelope samples (first sample index ``first``) at ``rate`` Hz."""
    samples = [float(v) for v in samples]
    msg = Float64MultiArray(layout=_layout('sample', len(samples)))
    msg.data = [float(first), float(rate), float(start_s)] + samples
    return msg


def msg_to_envelope(msg: Float64MultiArray) -> EnvelopeChunk:
    """Unpack a ``rhythm_envelope`` message; ParameterError if it is not in the layout."""
    data = np.asarray(msg.data, dtype=np.float64)
    if (msg.layout.data_offset != HEADER or len(data) < HEADER or data[0] < 0
            or not data[1] > 0 or not np.all(np.isfinite(data))):
        raise ParameterError(f'rhythm_envelope message has data_offset '
                             f'{msg.layout.data_offset} and {len(data)} elements; expected '
                             f'data_offset {HEADER} and [first_sample >= 0, rate > 0, '
                             'start_s, samples...], all finite.')
    return EnvelopeChunk(int(round(data[0])), float(data[1]), float(data[2]), data[HEADER:])


class EnvelopeFeed:
    """Envelope samples of one stream, realigned by index: gaps zero-filled, repeats dropped.

    ``take()`` returns the samples since the last call, contiguous from ``origin`` (the
    envelope index where the current decoder segment starts).
    """

    def __init__(self, start_s: float = None, origin: int = 0):
        self.start_s = start_s
        self.next = int(origin)          # index of the next sample to hand out
        self._pending = []

    def add(self, chunk: EnvelopeChunk) -> int:
        """Add a chunk of the same stream; return the number of zero-filled samples."""
        samples, gap = np.asarray(chunk.samples, dtype=float), 0
        if chunk.first > self.next:
            gap = chunk.first - self.next
            self._pending.append(np.zeros(gap))
        elif chunk.first < self.next:
            samples = samples[self.next - chunk.first:]
        self._pending.append(samples)
        self.next += gap + len(samples)
        return gap

    def take(self) -> np.ndarray:
        """Return and forget the samples added since the last call."""
        out = np.concatenate(self._pending) if self._pending else np.zeros(0)
        self._pending = []
        return out

    def restart(self, origin: int) -> None:
        """Start a new segment at envelope index ``origin`` (keep what is at or after it)."""
        data = self.take()
        first = self.next - len(data)
        if origin >= self.next:
            self.next = int(origin)
        elif origin >= first:
            self._pending = [data[origin - first:]]
        else:
            self._pending = [np.zeros(first - origin), data]
