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

"""The audio half of prosody_node and gesture_pipeline (:class:`AudioInput`)."""

import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from gesture_synth.errors import ParameterError
from gesture_synth.nodes.bridge.audio_info import audio_info_format, INFO_PERIOD_S
from gesture_synth.nodes.bridge.callbacks import guarded, throttled_warn
from gesture_synth.nodes.bridge.conversions import from_time_msg
from gesture_synth.nodes.bridge.diagnostics import Diagnostics
from gesture_synth.nodes.bridge.parameters import declare_end_idle, describe
from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, audio_info_sub_qos
from gesture_synth.nodes.messages import check_stamp


class AudioInput:
    """The audio half of prosody_node and gesture_pipeline: parameters, subscriptions, format.

    Declares the audio parameters on ``node``, subscribes ``audio`` and ``audio_info``,
    decodes each chunk, places it by
    :class:`gesture_synth.synthesis.stream_policy.AudioStreamPolicy`
    and calls ``on_samples(start_s, samples at 16 kHz)`` per chunk and ``on_end(start_s)``
    at the end of each stream; ``on_abandon()`` when an unexpected error drops the stream.
    """

    def __init__(self, node, lag_s: float, on_samples, on_end, on_abandon=None):
        from audio_common_msgs.msg import AudioData, AudioDataStamped, AudioInfo
        from gesture_synth.audio.io import MAX_CHANNELS, MAX_RATE_HZ, MIN_RATE_HZ, PCM_FORMATS
        from gesture_synth.synthesis.arrival import LagGuard, Restamper
        from gesture_synth.synthesis.stream_policy import (AudioStreamPolicy, FormatWait,
                                                           warm_up_resampling)
        self.node, self.on_samples, self.on_end = node, on_samples, on_end
        self.on_abandon = on_abandon
        self.warn = throttled_warn(node)
        d = node.declare_parameter
        d('stamped', True, describe('audio is AudioDataStamped (true) or AudioData (false); '
                                    'read-only.', read_only=True))
        d('sample_rate', 16000, describe('Audio rate [Hz] until audio_info arrives.',
                                         lo=MIN_RATE_HZ, hi=MAX_RATE_HZ))
        d('channels', 1, describe('Interleaved channels until audio_info arrives.',
                                  lo=1, hi=MAX_CHANNELS))
        d('sample_format', 'S16LE', describe(
            f'PCM format until audio_info arrives: one of {", ".join(PCM_FORMATS)}.'))
        d('gap_tolerance_s', 0.1, describe(
            'A chunk stamped this much later than the samples so far reach is a gap, '
            'filled with silence; smaller gaps add up until they reach it [s].',
            lo=0.001, hi=10.0))
        d('new_stream_gap_s', 2.0, describe(
            'A stamp gap longer than this starts a new stream [s].', lo=0.01, hi=60.0))
        d('stamp_source', 'header', describe(
            "Audio stamps: 'header' (a stamp far from ROS time is warned about once, then "
            "re-stamped on arrival) or 'arrival' (always re-stamped); read-only.",
            read_only=True))
        idle = declare_end_idle(node, 0.25, lag_s, 'audio')
        self.policy = AudioStreamPolicy(self._param('gap_tolerance_s'),
                                        self._param('new_stream_gap_s'), idle)
        self.restamper = Restamper(self._param('stamp_source'), 'audio header.stamp')
        self.lag = LagGuard(lag_s)
        self.stats = {'chunks': 0, 'bad_messages': 0, 'gaps': 0, 'streams': 0, 'ended': 0,
                      'dropouts': 0, 'skipped': 0}
        self.diagnostics = Diagnostics(node, 'audio input')
        self.format = None                  # (rate, channels, sample_format) from audio_info
        self.resampler = None
        self.format_wait, self._held = FormatWait(), []     # chunks before the format
        warm_up_resampling(self._param('sample_rate'))     # before the chain can match it
        self._info_type, self._info_sub, self._info_qos = AudioInfo, None, None
        self._last_info = None               # the fields of the last audio_info taken
        self._info_topic = node.resolve_topic_name('audio_info')
        self._adapt_info()
        node.create_timer(INFO_PERIOD_S, self._adapt_info)
        self._timer = node.create_timer(0.05, self._on_timer)
        node.add_on_set_parameters_callback(self._on_parameters)
        # the audio last: a source that waits for this subscriber finds it ready
        stamped = node.get_parameter('stamped').value
        node.create_subscription(AudioDataStamped if stamped else AudioData, 'audio',
                                 self._on_audio, AUDIO_SUB_QOS)

    @property
    def start_s(self) -> float:
        """Start stamp of the open stream [s]; None between streams."""
        return self.policy.start_s

    def _on_parameters(self, params) -> SetParametersResult:
        from gesture_synth.audio.io import PCM_FORMATS
        for p in params:
            if p.name == 'sample_format' and str(p.value).upper() not in PCM_FORMATS:
                return SetParametersResult(successful=False, reason=(
                    f'sample_format={p.value!r} must be one of {", ".join(PCM_FORMATS)}.'))
        for p in params:
            if p.name in ('gap_tolerance_s', 'new_stream_gap_s'):
                setattr(self.policy, p.name, float(p.value))
        return SetParametersResult(successful=True)

    def _param(self, name):
        return self.node.get_parameter(name).value

    def current_format(self) -> tuple:
        """Return (rate, channels, sample_format) from audio_info, else the parameters."""
        if self.format is not None:
            return self.format
        return (int(self._param('sample_rate')), int(self._param('channels')),
                str(self._param('sample_format')))

    def _adapt_info(self) -> None:
        """Subscribe audio_info with the QoS its publishers offer (volatile or latched).

        :func:`gesture_synth.synthesis.stream_policy.info_subscription` decides; checked
        every INFO_PERIOD_S, so a publisher of another kind that comes later is matched too.
        Before any publisher is seen it subscribes best effort and volatile, which matches
        every publisher: a source that starts at once (its first chunk before the next
        check) still gives its format (test_ros_ready lost its first chunk to that).
        """
        from gesture_synth.synthesis.stream_policy import info_subscription
        want = info_subscription(
            (i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
             i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
            for i in self.node.get_publishers_info_by_topic(self._info_topic))
        if want is None:          # no publisher seen yet: a subscription that matches any
            want = self._info_qos or (False, False)
        if want == self._info_qos:
            return
        if self._info_sub is not None:
            self.node.destroy_subscription(self._info_sub)
        reliable, latched = want
        self._info_sub = self.node.create_subscription(
            self._info_type, 'audio_info', self._on_info, audio_info_sub_qos(reliable, latched))
        self._info_qos = want
        self.node.get_logger().info(
            f'audio_info: subscribed {"reliable" if reliable else "best effort"}, '
            f'{"transient-local" if latched else "volatile"}, as its publishers offer')

    def _on_info(self, msg) -> None:
        # the same message again (a publisher's repeat, or the latched sample that a new
        # subscription of _adapt_info is given once more) has been taken already
        key = (msg.sample_rate, msg.channels, msg.sample_format, msg.coding_format)
        if key == self._last_info:
            return
        self._last_info = key
        try:
            self.format = audio_info_format(msg)
            self.format_wait.end()
        except ParameterError as exc:
            self.stats['bad_messages'] += 1
            self.warn(f'{exc}; keeping {self.current_format()}')
        self._release()

    def _on_audio(self, msg) -> None:
        """Take a chunk, or hold it while its format may still come (:class:`FormatWait`)."""
        if (self.format is None and not self.format_wait.over      # (no graph query after)
                and self.format_wait.hold(time.monotonic(), False,
                                          self.node.count_publishers(self._info_topic) > 0)):
            if not self._held:
                self._adapt_info()          # the QoS its publishers offer, at once
            self._held.append(msg)
            return
        self._release()
        self._take_one(msg)

    def _release(self) -> None:
        """Take the chunks held for the format, in order."""
        held, self._held = self._held, []
        for msg in held:
            self._take_one(msg)

    def _take_one(self, msg) -> None:
        bad = self.stats['bad_messages']
        self.stats['bad_messages'] += 1        # undone below unless the chunk failed
        with guarded(self.warn, 'dropped an audio chunk', self.abandon_stream):
            self._take(msg)
            self.stats['bad_messages'] = bad

    def _stamp(self, msg) -> float:
        from gesture_synth.errors import AudioError
        if not hasattr(msg, 'header'):
            return 0.0
        if not 0 <= msg.header.stamp.nanosec < 1_000_000_000:
            raise AudioError(f'header.stamp.nanosec = {msg.header.stamp.nanosec} is not '
                             'in 0..999999999')
        return check_stamp(from_time_msg(msg.header.stamp), 'header.stamp')

    def _take(self, msg) -> None:
        from gesture_synth.audio.io import pcm_to_float
        from gesture_synth.errors import AudioError
        from gesture_synth.synthesis.stream_policy import clean_samples
        data = msg.audio.data if hasattr(msg, 'audio') else msg.data
        if len(data) == 0:
            raise AudioError('the chunk is empty')
        fmt = self.current_format()
        x, n_bad, clipped = clean_samples(pcm_to_float(bytes(data), fmt[2], fmt[1]))
        stamp = self._on_time(self._stamp(msg), len(x) / fmt[0])
        if stamp is None:
            return
        if n_bad:
            self.stats['dropouts'] += 1
            self.warn(f'audio chunk with {n_bad} non-finite samples: treated as a dropout '
                      '(zeroed)')
        if clipped:
            self.warn('audio chunk with samples beyond full scale (+-1): clipped')
        place = self.policy.place(stamp, fmt)
        if place.gap_s:
            self.stats['gaps'] += 1
        if place.new_stream:
            self.warn(f'{place.reason}: starting a new stream')
            self.end_stream()
        elif place.fill:
            self.warn(f'the audio stamps run {place.gap_s:.3f} s ahead of its samples (lost '
                      'chunks?): filled with silence')
            x = np.concatenate([np.zeros(place.fill, np.float32), x])
        if not self.policy.open:
            self._start(stamp, fmt)
        self.policy.advance(len(x), time.monotonic())
        self.stats['chunks'] += 1
        self.on_samples(self.start_s, self.resampler.push(x))

    def _on_time(self, stamp: float, duration: float):
        """Return the chunk's stamp on ROS time, or None to skip it (the chain is behind).

        :class:`gesture_synth.synthesis.arrival.Restamper` and ``LagGuard`` decide; here
        their warnings are logged and the skips counted.
        """
        now = self.node.get_clock().now().nanoseconds * 1e-9
        stamp, warning = self.restamper.restamp(stamp, now)
        if warning:
            self.node.get_logger().warning(warning)
        if stamp <= 0.0:
            return stamp                            # unstamped: its lateness is unknown
        step = self.lag.observe(stamp + duration, duration, now)
        if step.warning:
            self.node.get_logger().warning(step.warning)
        if step.skip:
            self.stats['skipped'] += 1
            return None
        if step.resume:
            self.node.get_logger().warning(
                f'caught up to now ({step.late_s:.2f} s behind the audio): '
                f'{self.lag.skipped_s:.2f} s of audio skipped in {self.lag.episodes} '
                'episode(s); a new stream starts')
            self.end_stream()
        return stamp

    def _start(self, stamp: float, fmt: tuple) -> None:
        from gesture_synth.audio.io import StreamResampler
        from gesture_synth.timing import WORKING_SR
        if stamp <= 0.0:
            stamp = self.node.get_clock().now().nanoseconds * 1e-9
        self.policy.begin(stamp, fmt)
        self.resampler = StreamResampler(fmt[0], WORKING_SR)
        self.stats['streams'] += 1

    def end_stream(self) -> None:
        """Finish the current stream (if any): last samples out, then ``on_end()``."""
        if not self.policy.open:
            return
        start_s = self.policy.end()
        tail = self.resampler.flush()
        try:
            if len(tail):
                self.on_samples(start_s, tail)
            self.on_end(start_s)
        finally:
            self.stats['ended'] += 1

    def abandon_stream(self) -> None:
        """Drop the current stream after an unexpected error (a new one starts afresh)."""
        self.policy.end()
        self.resampler = None
        if self.on_abandon is not None:
            self.on_abandon()

    def _on_timer(self) -> None:
        if self.format_wait.expired(time.monotonic()):
            self.warn(f'no audio_info came within {self.format_wait.wait_s:g} s of the first '
                      f'chunk though it has a publisher: decoding as {self.current_format()}')
            self._release()
        if self.policy.idle(time.monotonic()):
            with guarded(self.warn, 'could not finish the stream'):
                self.end_stream()
        lag = self.lag
        self.diagnostics.report(
            lag.skipping or lag.late_s > lag.lag_s,
            f'{lag.late_s:.2f} s behind the audio' + (', catching up' if lag.skipping else ''),
            dict(self.stats, late_s=round(lag.late_s, 3), worst_late_s=round(lag.worst_s, 3),
                 skipped_s=round(lag.skipped_s, 3), catch_ups=lag.episodes,
                 late_episodes=lag.late_episodes,
                 longest_catch_up_s=round(lag.longest_catch_up_s, 3),
                 restamped=self.restamper.restamped))
