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

"""prosody_node: the audio subscriber; speech chunks in, prosodic-unit labels and rhythm out.

Subscribes ``audio`` (``audio_common_msgs/AudioDataStamped``, or ``AudioData`` with
``stamped:=false``) with a best-effort QoS of depth 100 (it matches reliable and best-effort
publishers alike) and the latched ``audio_info``. The PCM format comes from ``audio_info``
once it has arrived, from the parameters ``sample_rate``, ``channels``, ``sample_format``
until then. Chunks are decoded (:func:`gesture_synth.audio_io.pcm_to_float`), resampled to
16 kHz by a streaming polyphase filter that carries its state across chunks (the same filter
as ``scipy.signal.resample_poly``, so chunk borders do not click) and pushed into
:class:`gesture_synth.live.LiveProsody`. Publishes ``prosody_labels`` and
``rhythm_envelope`` in the layout of :mod:`gesture_synth.nodes.messages`.

Streams: a stream starts with the first chunk (its header stamp is the stream start). A gap
in the stamps (a chunk later than the previous one's end by more than ``gap_tolerance_s``)
is warned about and filled with silence, so that frame indices keep matching the audio
clock; a gap of more than ``new_stream_gap_s``, stamps that go back by as much, a change of
format, or no audio for ``new_stream_gap_s`` of wall time end the stream: the held-back
labels are published, then the end-of-stream marker (a message of no labels). Unstamped
audio (``stamped:=false``, or a zero stamp) is timed by its sample count from the wall time
of its first chunk, so its gaps cannot be seen. A bad message (unknown format, a payload that
is not whole frames, empty) is dropped with a throttled warning; the node keeps running.
"""

import contextlib
import sys
import time
import warnings

from audio_common_msgs.msg import AudioData, AudioDataStamped, AudioInfo
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, Int32MultiArray

from ..audio_io import pcm_to_float, PCM_FORMATS, StreamResampler
from ..errors import AudioError, GestureSynthError, ParameterError
from ..live import LiveProsody, split_lag
from ..synthesizer import Synthesizer
from ..timing import WORKING_SR
from .messages import check_stamp, ENVELOPE_RATE, envelope_to_msg, labels_to_msg
from .ros_bridge import (bridge_logging, describe, from_time_msg, LATCHED_QOS, run,
                         unbridge_logging)

#: Audio subscription: best effort matches every publisher; 100 chunks = 2 s of 20 ms.
AUDIO_SUB_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                           history=HistoryPolicy.KEEP_LAST)
#: Labels and envelope: every frame matters; reliable, 10 s of 20 ms chunks in flight.
PROSODY_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
#: coding_format values of AudioInfo that mean raw PCM.
RAW_CODINGS = ('', 'wave', 'wav', 'raw', 'pcm')
LAG_RANGE = (0.2, 10.0)


class AudioInput:
    """The audio half shared by prosody_node and gesture_pipeline (see the module doc).

    Declares the audio parameters on ``node``, subscribes ``audio`` and ``audio_info``, and
    calls ``on_samples(start_s, samples at 16 kHz)`` per chunk and ``on_end(start_s)`` at
    the end of each stream; ``on_abandon()`` when an unexpected error drops the stream.
    """

    def __init__(self, node: Node, on_samples, on_end, on_abandon=None):
        self.node, self.on_samples, self.on_end = node, on_samples, on_end
        self.on_abandon = on_abandon
        d = node.declare_parameter
        d('stamped', True, describe('audio is AudioDataStamped (true) or AudioData (false); '
                                    'read-only.', read_only=True))
        d('sample_rate', 16000, describe('Audio rate [Hz] until audio_info arrives.',
                                         lo=1000, hi=384000))
        d('channels', 1, describe('Interleaved channels until audio_info arrives.',
                                  lo=1, hi=64))
        d('sample_format', 'S16LE', describe(
            f'PCM format until audio_info arrives: one of {", ".join(PCM_FORMATS)}.'))
        d('gap_tolerance_s', 0.1, describe(
            'A chunk this much later than the previous one ends is a gap [s].',
            lo=0.001, hi=10.0))
        d('new_stream_gap_s', 2.0, describe(
            'A gap (or a silence of the topic) longer than this ends the stream [s].',
            lo=0.01, hi=60.0))
        if not node.has_parameter('warn_period_s'):
            d('warn_period_s', 2.0, describe('Shortest time between two warnings of a kind [s].',
                                             lo=0.0, hi=60.0))
        self.stats = {'chunks': 0, 'bad_messages': 0, 'gaps': 0, 'streams': 0, 'ended': 0,
                      'dropouts': 0}
        self.format = None                  # (rate, channels, sample_format) from audio_info
        self.start_s = None                 # stream start stamp [s]; None: no stream
        self.resampler = None
        self.stream_format = None
        self.prev_end_s = 0.0
        self.last_rx = 0.0
        self.n_native = 0
        stamped = node.get_parameter('stamped').value
        node.create_subscription(AudioDataStamped if stamped else AudioData, 'audio',
                                 self._on_audio, AUDIO_SUB_QOS)
        node.create_subscription(AudioInfo, 'audio_info', self._on_info, LATCHED_QOS)
        self._timer = node.create_timer(0.1, self._on_timer)
        node.add_on_set_parameters_callback(self._on_parameters)

    @staticmethod
    def _on_parameters(params) -> SetParametersResult:
        for p in params:
            if p.name == 'sample_format' and str(p.value).upper() not in PCM_FORMATS:
                return SetParametersResult(successful=False, reason=(
                    f'sample_format={p.value!r} must be one of {", ".join(PCM_FORMATS)}.'))
        return SetParametersResult(successful=True)

    def _param(self, name):
        return self.node.get_parameter(name).value

    def warn(self, text: str) -> None:
        """Log a warning, at most once per warn_period_s for each call site."""
        self.node.get_logger().warning(text, throttle_duration_sec=float(
            self._param('warn_period_s')))

    def current_format(self) -> tuple:
        """Return (rate, channels, sample_format) from audio_info, else the parameters."""
        if self.format is not None:
            return self.format
        return (int(self._param('sample_rate')), int(self._param('channels')),
                str(self._param('sample_format')))

    def _on_info(self, msg: AudioInfo) -> None:
        fmt = (int(msg.sample_rate), int(msg.channels), str(msg.sample_format).upper())
        problem = None
        if not 1000 <= fmt[0] <= 384000:
            problem = f'sample_rate={fmt[0]} Hz (need 1000..384000)'
        elif not 1 <= fmt[1] <= 64:
            problem = f'channels={fmt[1]} (need 1..64)'
        elif fmt[2] not in PCM_FORMATS:
            problem = f'sample_format={msg.sample_format!r} (need one of {PCM_FORMATS})'
        elif str(msg.coding_format).lower() not in RAW_CODINGS:
            problem = (f'coding_format={msg.coding_format!r} (need raw PCM: set the capture '
                       "node's format to 'wave')")
        if problem:
            self.stats['bad_messages'] += 1
            self.warn(f'ignored audio_info with {problem}; keeping {self.current_format()}')
            return
        self.format = fmt

    def _on_audio(self, msg) -> None:
        bad = self.stats['bad_messages']
        self.stats['bad_messages'] += 1        # undone below unless the chunk failed
        with guarded(self.warn, 'dropped an audio chunk', self.abandon_stream):
            self._take(msg)
            self.stats['bad_messages'] = bad

    def _take(self, msg) -> None:
        data = msg.audio.data if hasattr(msg, 'audio') else msg.data
        if len(data) == 0:
            raise AudioError('the chunk is empty')
        rate, channels, sample_format = self.current_format()
        stamp = 0.0
        if hasattr(msg, 'header'):
            if not 0 <= msg.header.stamp.nanosec < 1_000_000_000:
                raise AudioError(f'header.stamp.nanosec = {msg.header.stamp.nanosec} is not '
                                 'in 0..999999999')
            stamp = check_stamp(from_time_msg(msg.header.stamp), 'header.stamp')
        x = self._dropouts(pcm_to_float(bytes(data), sample_format, channels))
        now = time.monotonic()
        if self.start_s is not None and self.stream_format != (rate, channels, sample_format):
            self.end_stream()
        if self.start_s is not None and stamp > 0.0:
            gap = stamp - self.prev_end_s
            if abs(gap) > float(self._param('new_stream_gap_s')):
                self.stats['gaps'] += 1
                self.warn(f'audio stamps jump by {gap:+.3f} s: starting a new stream')
                self.end_stream()
            elif gap > float(self._param('gap_tolerance_s')):
                self.stats['gaps'] += 1
                self.warn(f'gap of {gap:.3f} s in the audio stamps (lost chunks?): filled '
                          'with silence')
                x = np.concatenate([np.zeros(int(round(gap * rate)), np.float32), x])
                stamp -= gap
        if self.start_s is None:
            self._start(stamp, (rate, channels, sample_format))
        self.n_native += len(x)
        self.prev_end_s = (stamp if stamp > 0.0 else self.prev_end_s) + len(x) / rate
        self.last_rx = now
        self.stats['chunks'] += 1
        self.on_samples(self.start_s, self.resampler.push(x))

    def _dropouts(self, x: np.ndarray) -> np.ndarray:
        """Zero non-finite samples (a dropout) and clip beyond full scale, with a warning.

        NaN or inf would poison the running normalisation and the decoder for the rest of
        the stream; a float sample beyond +-1 is clipped as a converter would.
        """
        bad = ~np.isfinite(x)
        if bad.any():
            x = np.where(bad, 0.0, x).astype(np.float32)
            self.stats['dropouts'] += 1
            self.warn(f'audio chunk with {int(bad.sum())} non-finite samples: treated as a '
                      'dropout (zeroed)')
        if np.abs(x).max(initial=0.0) > 1.0:
            x = np.clip(x, -1.0, 1.0).astype(np.float32)
            self.warn('audio chunk with samples beyond full scale (+-1): clipped')
        return x

    def _start(self, stamp: float, fmt: tuple) -> None:
        if stamp <= 0.0:
            stamp = self.node.get_clock().now().nanoseconds * 1e-9
        self.start_s, self.prev_end_s, self.n_native = stamp, stamp, 0
        self.stream_format = fmt
        self.resampler = StreamResampler(fmt[0], WORKING_SR)
        self.stats['streams'] += 1

    def end_stream(self) -> None:
        """Finish the current stream (if any): last samples out, then ``on_end()``."""
        if self.start_s is None:
            return
        start_s, self.start_s = self.start_s, None
        tail = self.resampler.flush()
        try:
            if len(tail):
                self.on_samples(start_s, tail)
            self.on_end(start_s)
        finally:
            self.stats['ended'] += 1

    def abandon_stream(self) -> None:
        """Drop the current stream after an unexpected error (a new one starts afresh)."""
        self.start_s, self.resampler = None, None
        if self.on_abandon is not None:
            self.on_abandon()

    def _on_timer(self) -> None:
        if (self.start_s is not None
                and time.monotonic() - self.last_rx > float(self._param('new_stream_gap_s'))):
            with guarded(self.warn, 'could not finish the stream'):
                self.end_stream()


@contextlib.contextmanager
def guarded(warn, what: str, on_error=None):
    """Run a callback body: package errors and core warnings become throttled ROS warnings.

    A node never dies on one bad message: the message is dropped, ``warn`` says why. Any
    other exception (one that no check foresaw) is warned about too, and ``on_error()``
    then resets the stream state it may have left half-changed.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            yield
        except GestureSynthError as exc:
            warn(f'{what}: {exc}')
        except Exception as exc:  # no exception type may kill a callback
            warn(f'{what}: unexpected {type(exc).__name__}: {exc}; the stream is reset')
            if on_error is not None:
                on_error()
    for w in caught:
        warn(f'{what}: {w.message}')


def declare_model_parameters(node: Node) -> tuple:
    """Declare ``model``, ``lag_s``, ``latency_reserve_s`` (read-only) on node.

    Returns (Synthesizer, lag_s, budget_s): the core gets the budget ``lag_s -
    latency_reserve_s`` (:func:`gesture_synth.live.split_lag`), the rest covers chunking,
    transport and processing, so that a trajectory stamped speech time + lag_s arrives
    before it is due.
    """
    node.declare_parameter('model', '', describe(
        "Model file ('' = the shipped model); read-only.", read_only=True))
    node.declare_parameter('lag_s', 1.0, describe(
        'Live lag [s]: motion plays this long after its speech (prosody_node and '
        'decoder_node must agree); read-only.', lo=LAG_RANGE[0], hi=LAG_RANGE[1],
        read_only=True))
    node.declare_parameter('latency_reserve_s', 0.15, describe(
        'Part of lag_s kept for chunking, transport and processing [s]; read-only.',
        lo=0.0, hi=5.0, read_only=True))
    lag_s = float(node.get_parameter('lag_s').value)
    reserve = float(node.get_parameter('latency_reserve_s').value)
    if lag_s - reserve < 0.1:
        raise ParameterError(f'latency_reserve_s={reserve:g} leaves less than 0.1 s of '
                             f'lag_s={lag_s:g} to the decoder; lower it or raise lag_s.')
    synth = Synthesizer.load(node.get_parameter('model').value or None, lag_s=lag_s)
    return synth, lag_s, lag_s - reserve


def warm_up(synth, label_lag: int, decode_lag: int = None, retarget=None) -> None:
    """Run the core once on 2 s of quiet noise (loads the compiled numba code).

    Without it the first chunk of the first stream is slowed by loading, and the first
    gestures miss their lag.
    """
    x = 0.01 * np.random.default_rng(0).standard_normal(2 * WORKING_SR)
    prosody = LiveProsody(synth.model, label_lag)
    labels, envelope = prosody.push(x)
    labels += prosody.flush()
    if decode_lag is None:
        return
    from ..live import LiveDecoder
    decoder = LiveDecoder(synth, decode_lag, keep_s=synth.lag_s)
    traj = decoder.push(labels, envelope)
    tail = decoder.flush(end_s=len(labels) * 0.025)
    if retarget is not None:
        for part in (traj, tail):
            if len(part):
                retarget.apply(part)


class ProsodyNode(Node):
    """Audio in; per-frame prosodic-unit labels and the rhythm envelope out."""

    def __init__(self, **kwargs):
        super().__init__('prosody_node', **kwargs)
        self._log_handler = bridge_logging(self)
        self.synth, self.lag_s, budget = declare_model_parameters(self)
        self.label_lag = split_lag(budget)[0]
        warm_up(self.synth, self.label_lag)
        self._labels_pub = self.create_publisher(Int32MultiArray, 'prosody_labels',
                                                 PROSODY_QOS)
        self._env_pub = self.create_publisher(Float64MultiArray, 'rhythm_envelope',
                                              PROSODY_QOS)
        self._reset()
        self.audio = AudioInput(self, self._on_samples, self._on_end, self._reset)
        self.get_logger().info(f'prosody: label lag {self.label_lag} frames (lag_s '
                               f'{self.lag_s:g} s); audio format until audio_info: '
                               f'{self.audio.current_format()}')

    def _reset(self) -> None:
        self.live = LiveProsody(self.synth.model, self.label_lag)
        self.n_frames = 0
        self.n_envelope = 0

    def _on_samples(self, start_s: float, samples: np.ndarray) -> None:
        labels, envelope = self.live.push(samples)
        self._publish(start_s, labels, envelope)

    def _publish(self, start_s: float, labels, envelope=()) -> None:
        if len(envelope):
            self._env_pub.publish(envelope_to_msg(self.n_envelope, ENVELOPE_RATE, start_s,
                                                  envelope))
            self.n_envelope += len(envelope)
        if len(labels):
            self._labels_pub.publish(labels_to_msg(self.n_frames, start_s, labels))
            self.n_frames += len(labels)

    def _on_end(self, start_s: float) -> None:
        try:
            self._publish(start_s, self.live.flush())
        finally:
            self._labels_pub.publish(labels_to_msg(self.n_frames, start_s, []))
            self.get_logger().info(f'end of stream after {self.n_frames} frames')
            self._reset()

    def destroy_node(self):
        """Detach the logging bridge, then destroy the node."""
        unbridge_logging(self._log_handler)
        return super().destroy_node()


def main(args=None) -> int:
    """Run the prosody_node until shut down."""
    return run(ProsodyNode, 'prosody_node', args)


if __name__ == '__main__':
    sys.exit(main())
