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
    layout.dim = [MultiArrayDimension(label='frame', size=n, stride=n),
                  MultiArrayDimension(label='lag_ms', size=lag, stride=0)]   # optional
    data[0]    = index of the first frame in this message (frame k covers the speech
                 from k * 25 ms after the stream start)
    data[1:3]  = stream start stamp (sec, nanosec): header stamp of the stream's first
                 audio sample
    data[3:]   = n prosodic-unit labels (eq. 5), one per 25 ms frame, consecutive

A message with n = 0 labels marks the end of the stream: the decoder commits what it holds.
Consecutive messages of a stream continue each other's frame indices; a jump is a gap.
The second dimension (``lag_ms``, no data of its own) carries the ``lag_s`` the labels were
made for, so that a decoder with another lag warns instead of mistiming the motion;
messages without it are accepted unchecked.

Every header field is checked against what a real stream can hold before anything is sized
from it: indices within :data:`MAX_STREAM_S` of stream, stamps from 0 to :data:`MAX_STAMP_S`
(seconds that fit the messages' int32 with a day of stream after them), the envelope at
:data:`ENVELOPE_RATE` (:data:`gesture_synth.timing.ENVELOPE_RATE`, read from the wire and
checked). A field out of range is a :class:`ParameterError` naming it.

``rhythm_envelope`` (``std_msgs/Float64MultiArray``; float64 so that indices and stamps are
exact)::

    layout.data_offset = 3
    layout.dim = [MultiArrayDimension(label='sample', size=n, stride=n)]
    data[0]    = index of the first envelope sample (sample j is at j / rate after the start)
    data[1]    = rate [Hz] of the envelope (rhythm.ENVELOPE_RATE, 80)
    data[2]    = stream start stamp [s]
    data[3:]   = n samples of the 700-1300 Hz rhythm envelope (eq. 8's input)
"""

from dataclasses import dataclass

import numpy as np
from std_msgs.msg import (Float64MultiArray, Int32MultiArray, MultiArrayDimension,
                          MultiArrayLayout)

from gesture_synth.errors import ParameterError
# EnvelopeFeed and MAX_FILL live in the core; re-exported for the nodes and their tests
from gesture_synth.synthesis.stream_policy import EnvelopeFeed, MAX_FILL  # noqa: F401
from gesture_synth.timing import ENVELOPE_RATE as _CORE_ENVELOPE_RATE, HOP_S

#: Header elements in front of the payload of both messages.
HEADER = 3
#: Two stream starts closer than this [s] are the same stream.
SAME_START_S = 1e-6
#: The longest stream [s] whose indices a message may carry (a day).
MAX_STREAM_S = 24 * 3600.0
#: Frames of 25 ms in the longest stream.
MAX_FRAME = int(MAX_STREAM_S / HOP_S)
#: Rate of the rhythm envelope [Hz] that the decoder reads (the core's).
ENVELOPE_RATE = float(_CORE_ENVELOPE_RATE)
#: Envelope samples in the longest stream.
MAX_ENVELOPE_INDEX = int(MAX_STREAM_S * ENVELOPE_RATE)
#: Latest stream start stamp [s]: int32 seconds, with a day of stream and a minute of lag.
MAX_STAMP_S = float(2 ** 31 - 1) - MAX_STREAM_S - 60.0


def check_stamp(stamp_s: float, what: str) -> float:
    """Return ``stamp_s`` if it is a stream stamp (0..MAX_STAMP_S); else ParameterError."""
    if not (np.isfinite(stamp_s) and 0.0 <= stamp_s <= MAX_STAMP_S):
        raise ParameterError(f'{what} = {float(stamp_s):.9f} s is not a stream stamp '
                             f'(0..{MAX_STAMP_S:.0f} s)')
    return float(stamp_s)


@dataclass
class LabelChunk:
    """The content of one ``prosody_labels`` message."""

    first: int               # index of the first frame
    start_s: float           # stream start stamp [s]
    labels: np.ndarray       # [shape=(n,), int]
    lag_s: float = None      # lag_s the labels were made for (None: not carried)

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


def _check_header(topic: str, layout: MultiArrayLayout, data: np.ndarray, unit: str,
                  max_index: int, expected: str) -> int:
    """Check the header of a message of ``topic`` in the layout; return its payload length.

    ParameterError naming the topic and the field: a data_offset other than
    :data:`HEADER`, fewer elements than the header (or, for float data, one not finite:
    the message ``expected`` says what it should hold), or a first ``unit`` index (data[0])
    whose payload would reach beyond index ``max_index`` of a :data:`MAX_STREAM_S` stream.
    """
    floats = np.issubdtype(data.dtype, np.floating)
    if (layout.data_offset != HEADER or len(data) < HEADER
            or (floats and not np.all(np.isfinite(data)))):
        raise ParameterError(f'{topic} message has data_offset {layout.data_offset} and '
                             f'{len(data)} elements; expected data_offset {HEADER} and '
                             f'{expected}.')
    n = len(data) - HEADER
    if not 0 <= data[0] <= max_index - n:
        first = f'{data[0]:g}' if floats else f'{data[0]}'
        raise ParameterError(f'{topic} data[0] (first {unit}) = {first} is beyond a '
                             f'{MAX_STREAM_S / 3600:g} h stream (0..{max_index - n})')
    return n


def labels_to_msg(first: int, start_s: float, labels, lag_s: float = None) -> Int32MultiArray:
    """Pack frame labels (first frame index ``first``) of the stream started at start_s.

    ``lag_s`` (if given) is carried in the layout as ``lag_ms``.
    """
    labels = [int(v) for v in labels]
    check_stamp(start_s, 'stream start')
    sec = int(np.floor(start_s))
    nanosec = min(int(round((start_s - sec) * 1e9)), 999_999_999)
    msg = Int32MultiArray(layout=_layout('frame', len(labels)))
    if lag_s is not None:
        msg.layout.dim.append(MultiArrayDimension(label=LAG_DIM, size=int(round(lag_s * 1e3)),
                                                  stride=0))
    msg.data = [int(first), sec, nanosec] + labels
    return msg


def msg_to_labels(msg: Int32MultiArray) -> LabelChunk:
    """Unpack a ``prosody_labels`` message; ParameterError if it is not in the layout."""
    data = np.asarray(msg.data, dtype=np.int64)
    n = _check_header('prosody_labels', msg.layout, data, 'frame', MAX_FRAME,
                      '[first_frame >= 0, sec, nanosec, labels...] (see '
                      'gesture_synth.nodes.messages)')
    if not 0 <= data[2] < 1_000_000_000:
        raise ParameterError(f'prosody_labels data[2] (nanosec) = {data[2]} is not in '
                             '0..999999999')
    start_s = check_stamp(float(data[1]) + 1e-9 * float(data[2]),
                          'prosody_labels data[1:3] (stream start)')
    labels = data[HEADER:]
    if n and labels.min() < 0:
        raise ParameterError(f'prosody_labels data[3:] has the label {labels.min()}; labels '
                             'are >= 0')
    return LabelChunk(int(data[0]), start_s, labels, _lag_of(msg.layout))


#: Label of the layout dimension that carries lag_s [ms].
LAG_DIM = 'lag_ms'


def _lag_of(layout: MultiArrayLayout) -> float:
    """Return the lag_s a layout carries [s], or None."""
    for dim in layout.dim[1:]:
        if dim.label == LAG_DIM:
            return dim.size * 1e-3
    return None


def envelope_to_msg(first: int, rate: float, start_s: float, samples) -> Float64MultiArray:
    """Pack rhythm envelope samples (first sample index ``first``) at ``rate`` Hz."""
    samples = [float(v) for v in samples]
    msg = Float64MultiArray(layout=_layout('sample', len(samples)))
    msg.data = [float(first), float(rate), float(start_s)] + samples
    return msg


def msg_to_envelope(msg: Float64MultiArray) -> EnvelopeChunk:
    """Unpack a ``rhythm_envelope`` message; ParameterError if it is not in the layout."""
    data = np.asarray(msg.data, dtype=np.float64)
    _check_header('rhythm_envelope', msg.layout, data, 'sample', MAX_ENVELOPE_INDEX,
                  '[first_sample >= 0, rate > 0, start_s, samples...], all finite')
    if data[1] != ENVELOPE_RATE:
        raise ParameterError(f'rhythm_envelope data[1] (rate) = {data[1]:g} Hz; the envelope '
                             f'runs at {ENVELOPE_RATE:g} Hz (gesture_synth.audio.rhythm); dropped')
    start_s = check_stamp(data[2], 'rhythm_envelope data[2] (stream start)')
    return EnvelopeChunk(int(round(data[0])), float(data[1]), start_s, data[HEADER:])
