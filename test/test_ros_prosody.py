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

"""prosody_node with the real rclpy: frames cover the audio, indices are consecutive.

Also: bad input and gaps are survived and reported; the streaming resampler equals
scipy's resample_poly.
"""

import os
import time

import numpy as np
import pytest
import scipy.signal
import soundfile

from rosutil import require_audio_msgs, ros_context, Spinner, yaml_parameters

from rclpy.parameter import Parameter  # noqa: E402, I100
from std_msgs.msg import Float64MultiArray, Int32MultiArray  # noqa: E402

pytestmark = pytest.mark.ros
#: Topics of this run under their own namespace: concurrent runs may share a domain.
NS = f'/test_{os.getpid()}'


@pytest.mark.parametrize('native', [22050, 44100, 48000, 8000, 16000])
def test_stream_resampler_equals_resample_poly(native, rng):
    from gesture_synth.audio.io import StreamResampler
    x = rng.standard_normal(native // 2)
    g = np.gcd(native, 16000)
    want = scipy.signal.resample_poly(x, 16000 // g, native // g)
    r, out, i = StreamResampler(native), [], 0
    while i < len(x):                        # chunks of random size, down to one sample
        n = int(rng.integers(1, 700))
        out.append(r.push(x[i:i + n]))
        i += n
    out.append(r.flush())
    got = np.concatenate(out)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)


def test_stream_resampler_filters_a_huge_chunk_in_bounded_blocks(rng, monkeypatch):
    import tracemalloc
    from gesture_synth.audio.io import StreamResampler
    x = rng.standard_normal(192_000)             # 384 KB of S16 after an audio_info of 1 kHz
    want = scipy.signal.resample_poly(x[:3000], 16, 1)
    monkeypatch.setattr(StreamResampler, 'BLOCK_ELEMENTS', 100)   # many small blocks
    r = StreamResampler(1000)
    got = np.concatenate([r.push(x[:3000]), r.flush()])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    monkeypatch.undo()
    r = StreamResampler(1000)
    tracemalloc.start()
    try:
        out = r.push(x)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(out) > 3_000_000
    assert peak < 64e6                           # the 12 MB output and a few MB of blocks


def _prime(spin, pub, empty, node) -> None:
    """Send empty chunks until the node has matched the publisher (it counts them as bad).

    A best-effort subscription that has not matched yet loses what is sent: without this
    the first chunks of a test could vanish.
    """
    def heard():
        pub.publish(empty)
        return node.audio.stats['bad_messages'] > 0
    assert spin.wait_for(heard, timeout_s=10.0, poll_s=0.05)
    time.sleep(0.2)
    node.audio.stats['bad_messages'] = 0


def _ros_now(node) -> float:
    """Return the node's ROS time [s]: audio stamps far from it would be re-stamped."""
    return node.get_clock().now().nanoseconds * 1e-9


def _chunks(y: np.ndarray, rate: int, chunk_s: float = 0.02):
    n = int(round(chunk_s * rate))
    return [y[i:i + n] for i in range(0, len(y), n)]


def _audio_msg(msgs, samples: np.ndarray, stamp_s: float):
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    m = msgs.AudioDataStamped()
    m.header.stamp = to_time_msg(stamp_s)
    m.audio.data = np.ascontiguousarray(samples, dtype='<i2').tobytes()
    return m


#: The tests' lag: audio published faster than real time to a node that a loaded host slows
#: below it falls behind; a lag this long keeps it from catching up (skipping) mid-test.
TEST_LAG_S = 10.0


def _graph(ctx, msgs, rate, lag_s=TEST_LAG_S):
    import rclpy
    from gesture_synth.nodes.messages import msg_to_envelope, msg_to_labels
    from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, LATCHED_QOS, PROSODY_QOS
    from gesture_synth.nodes.prosody_node import ProsodyNode
    node = ProsodyNode(context=ctx, namespace=NS, parameter_overrides=[
        Parameter('new_stream_gap_s', value=0.5), Parameter('end_idle_s', value=0.5),
        Parameter('warn_period_s', value=0.0), Parameter('lag_s', value=float(lag_s))])
    probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
    labels, envelope = [], []
    probe.create_subscription(Int32MultiArray, 'prosody_labels',
                              lambda m: labels.append(msg_to_labels(m)), PROSODY_QOS)
    probe.create_subscription(Float64MultiArray, 'rhythm_envelope',
                              lambda m: envelope.append(msg_to_envelope(m)), PROSODY_QOS)
    audio = probe.create_publisher(msgs.AudioDataStamped, 'audio', AUDIO_SUB_QOS)
    info = probe.create_publisher(msgs.AudioInfo, 'audio_info', LATCHED_QOS)
    info.publish(msgs.AudioInfo(channels=1, sample_rate=rate, sample_format='S16LE',
                                coding_format='wave'))
    return node, probe, audio, info, labels, envelope


def _play(spin, pub, msgs, chunks, rate, t0, node, pause_s=0.002):
    """Publish chunks stamped from t0 on, at most 50 in flight (the queue holds 100)."""
    stats, t = node.audio.stats, t0
    base = stats['chunks'] + stats['bad_messages']
    for i, c in enumerate(chunks):
        assert spin.wait_for(lambda: stats['chunks'] + stats['bad_messages'] >= base + i - 50)
        pub.publish(_audio_msg(msgs, c, t))
        t += len(c) / rate
        time.sleep(pause_s)
    return t


def test_labels_cover_the_audio_with_consecutive_frames(sentence_wav):
    msgs = require_audio_msgs()
    y, rate = soundfile.read(sentence_wav, dtype='int16')        # espeak: 22050 Hz
    with ros_context() as ctx:
        node, probe, audio, _, labels, envelope = _graph(ctx, msgs, rate)
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: node.audio.format is not None)
            _prime(spin, audio, msgs.AudioDataStamped(), node)
            t0 = _ros_now(node)
            _play(spin, audio, msgs, _chunks(y, rate), rate, t0, node)
            assert spin.wait_for(lambda: labels and labels[-1].end, timeout_s=20.0)
    duration = len(y) / rate
    body, end = labels[:-1], labels[-1]
    n = sum(len(c.labels) for c in body)
    assert abs(n - duration / 0.025) <= 2                       # one label per 25 ms
    firsts = np.array([c.first for c in labels])
    sizes = np.array([len(c.labels) for c in body])
    assert firsts[0] == 0 and np.array_equal(firsts[1:], np.cumsum(sizes))
    assert end.first == n
    assert all(c.start_s == pytest.approx(t0, abs=1e-6) for c in labels)
    # the same labels as the core's LiveProsody on the whole file resampled at once
    from gesture_synth.audio.io import pcm_to_float, resample
    from gesture_synth.synthesis.live import LiveProsody
    x = resample(pcm_to_float(y.astype('<i2').tobytes(), 'S16LE', 1), rate, 16000)
    ref = LiveProsody(node.synth.model, node.label_lag)
    want = ref.push(x)[0] + ref.flush()
    got = np.concatenate([c.labels for c in body])
    assert len(got) == len(want)
    assert np.mean(got == np.asarray(want)) > 0.99
    env_first = np.array([c.first for c in envelope])
    env_sizes = np.array([len(c.samples) for c in envelope])
    assert env_first[0] == 0 and np.array_equal(env_first[1:], np.cumsum(env_sizes)[:-1])
    assert abs(env_sizes.sum() - duration * 80.0) <= 2
    assert node.audio.stats['gaps'] == 0 and node.audio.stats['bad_messages'] == 0


def test_bad_messages_do_not_kill_it_and_a_gap_is_reported(sentence_wav):
    msgs = require_audio_msgs()
    y, rate = soundfile.read(sentence_wav, dtype='int16')
    y = y[:int(3.0 * rate)]
    with ros_context() as ctx:
        node, probe, audio, info, labels, _ = _graph(ctx, msgs, rate)
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: node.audio.format is not None)
            _prime(spin, audio, msgs.AudioDataStamped(), node)
            chunks = _chunks(y, rate)
            t = _play(spin, audio, msgs, chunks[:50], rate, _ros_now(node), node)
            odd = _audio_msg(msgs, chunks[50], t)
            odd.audio.data = odd.audio.data[:-1]                 # not whole S16LE frames
            audio.publish(odd)
            audio.publish(_audio_msg(msgs, chunks[50][:0], t))    # empty
            info.publish(msgs.AudioInfo(channels=1, sample_rate=rate, sample_format='S17XE'))
            time.sleep(0.2)
            _play(spin, audio, msgs, chunks[50:], rate, t + 0.3, node)  # 0.3 s missing
            assert spin.wait_for(lambda: labels and labels[-1].end, timeout_s=20.0)
    stats = node.audio.stats
    assert stats['bad_messages'] == 3 and stats['gaps'] == 1 and stats['streams'] == 1
    assert node.audio.format == (rate, 1, 'S16LE')               # the bad info was ignored
    n = sum(len(c.labels) for c in labels)
    assert abs(n - (len(y) / rate + 0.3) / 0.025) <= 2            # the gap is filled
    firsts = np.array([c.first for c in labels])
    assert np.array_equal(firsts[1:], np.cumsum([len(c.labels) for c in labels])[:-1])


def test_a_long_stamp_jump_starts_a_new_stream(sentence_wav):
    msgs = require_audio_msgs()
    y, rate = soundfile.read(sentence_wav, dtype='int16')
    y = y[:int(1.5 * rate)]
    with ros_context() as ctx:
        node, probe, audio, _, labels, _ = _graph(ctx, msgs, rate)
        node.set_parameters([Parameter('new_stream_gap_s', value=1.0)])
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: node.audio.format is not None)
            _prime(spin, audio, msgs.AudioDataStamped(), node)
            t0 = _ros_now(node)
            t = _play(spin, audio, msgs, _chunks(y, rate), rate, t0, node)
            _play(spin, audio, msgs, _chunks(y, rate), rate, t + 5.0, node)
            assert spin.wait_for(lambda: sum(c.end for c in labels) == 2, timeout_s=20.0)
    ends = [k for k, c in enumerate(labels) if c.end]
    first, second = labels[:ends[0] + 1], labels[ends[0] + 1:]
    assert all(c.start_s == pytest.approx(t0) for c in first)
    assert second[0].first == 0 and second[0].start_s == pytest.approx(t + 5.0)
    assert node.audio.stats['streams'] == 2
    # remember_voice is off by default: the second stream started from the training speech
    assert node._norm is None


def test_parameters_of_the_yaml_are_accepted():
    require_audio_msgs()
    from gesture_synth.nodes.prosody_node import ProsodyNode
    cfg, overrides = yaml_parameters('prosody_node')
    with ros_context() as ctx:
        node = ProsodyNode(context=ctx, namespace=NS, parameter_overrides=overrides)
        try:
            for k, v in cfg.items():
                assert node.get_parameter(k).value == v, k
            result, = node.set_parameters([Parameter('lag_s', value=2.0)])
            assert not result.successful and 'read-only' in result.reason
            for name, value in (('gap_tolerance_s', 0.0), ('sample_format', 'MP3'),
                                ('channels', 0), ('stamped', False)):
                result, = node.set_parameters([Parameter(name, value=value)])
                assert not result.successful and result.reason, name
            result, = node.set_parameters([Parameter('sample_format', value='F32LE')])
            assert result.successful
        finally:
            node.destroy_node()


def test_unstamped_audio_is_timed_by_its_samples(sentence_wav):
    msgs = require_audio_msgs()
    import rclpy
    from gesture_synth.nodes.messages import msg_to_labels
    from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, PROSODY_QOS
    from gesture_synth.nodes.prosody_node import ProsodyNode
    y, rate = soundfile.read(sentence_wav, dtype='int16')
    y = y[:int(2.0 * rate)]
    with ros_context() as ctx:
        node = ProsodyNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter('stamped', value=False), Parameter('sample_rate', value=rate),
            Parameter('new_stream_gap_s', value=0.5),            # no audio_info: parameters
            Parameter('end_idle_s', value=0.5)])
        probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
        labels = []
        probe.create_subscription(Int32MultiArray, 'prosody_labels',
                                  lambda m: labels.append(msg_to_labels(m)), PROSODY_QOS)
        audio = probe.create_publisher(msgs.AudioData, 'audio', AUDIO_SUB_QOS)
        with Spinner(ctx, node, probe) as spin:
            _prime(spin, audio, msgs.AudioData(), node)
            t0 = node.get_clock().now().nanoseconds * 1e-9
            for i, c in enumerate(_chunks(y, rate)):
                assert spin.wait_for(lambda: node.audio.stats['chunks'] >= i - 50)
                audio.publish(msgs.AudioData(data=np.ascontiguousarray(c, '<i2').tobytes()))
                time.sleep(0.002)
            assert spin.wait_for(lambda: labels and labels[-1].end, timeout_s=20.0)
    assert abs(labels[-1].first - 2.0 / 0.025) <= 2
    assert labels[0].start_s == pytest.approx(t0, abs=1.0)       # wall time of the first
    assert node.audio.stats['gaps'] == 0


@pytest.mark.parametrize('durability', ['volatile', 'transient_local'])
def test_audio_info_arrives_from_volatile_and_latched_publishers(durability):
    """An audio_capture-style publisher offers volatile durability, ours transient-local.

    The latched one publishes once, before prosody_node exists: only a transient-local
    subscription gets that sample. The volatile one repeats (a volatile reader gets only
    what is sent after it matched). Either way the format arrives and neither end saw an
    incompatible QoS.
    """
    msgs = require_audio_msgs()
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from gesture_synth.nodes.prosody_node import ProsodyNode
    latched = durability == 'transient_local'
    qos = QoSProfile(depth=1 if latched else 10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                 else DurabilityPolicy.VOLATILE))
    incompatible = []
    info = msgs.AudioInfo(channels=2, sample_rate=44100, sample_format='S16LE',
                          coding_format='wave')
    with ros_context() as ctx:
        probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
        pub = probe.create_publisher(msgs.AudioInfo, 'audio_info', qos,
                                     event_callbacks=PublisherEventCallbacks(
                                         incompatible_qos=incompatible.append))
        pub.publish(info)
        node = ProsodyNode(context=ctx, namespace=NS)
        with Spinner(ctx, node, probe) as spin:
            def heard():
                if not latched:
                    pub.publish(info)
                return node.audio.format is not None
            assert spin.wait_for(heard, timeout_s=30.0, poll_s=0.1)
    assert node.audio.format == (44100, 2, 'S16LE')
    assert node.audio._info_qos == (True, latched)
    assert incompatible == []


def test_a_monotonic_clock_is_restamped_and_a_late_chain_catches_up(sentence_wav):
    """Stamps of another clock are moved onto ROS time; audio older than lag_s is skipped.

    The first part is stamped with a monotonic clock (1.8e9 s before ROS time): its stream
    starts near ROS time. Then a backlog stamped 3 s behind now (more than lag_s = 1 s)
    comes: it is skipped, counted and reported on diagnostics, and fresh audio starts a new
    stream at the present.
    """
    msgs = require_audio_msgs()
    from diagnostic_msgs.msg import DiagnosticArray
    y, rate = soundfile.read(sentence_wav, dtype='int16')
    chunks = _chunks(y[:int(1.0 * rate)], rate)
    with ros_context() as ctx:
        node, probe, audio, _, labels, _ = _graph(ctx, msgs, rate, lag_s=1.0)
        diagnostics = []
        probe.create_subscription(DiagnosticArray, 'diagnostics', diagnostics.append, 10)
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: node.audio.format is not None)
            _prime(spin, audio, msgs.AudioDataStamped(), node)
            _play(spin, audio, msgs, chunks, rate, time.monotonic(), node)
            assert spin.wait_for(lambda: labels and labels[-1].end, timeout_s=20.0)
            now = node.get_clock().now().nanoseconds * 1e-9
            n0 = len(labels)
            t = _play(spin, audio, msgs, chunks, rate, now - 3.0, node)       # behind
            _play(spin, audio, msgs, chunks, rate,
                  node.get_clock().now().nanoseconds * 1e-9, node)            # fresh
            assert spin.wait_for(lambda: labels[-1].end and len(labels) > n0, timeout_s=20.0)
            assert spin.wait_for(lambda: any(
                kv.key == 'catch_ups' and int(kv.value) >= 1
                for d in diagnostics for st in d.status for kv in st.values), timeout_s=10.0)
    assert abs(labels[0].start_s - now) < 60.0                    # on ROS time, not 2345 s
    assert node.audio.restamper.restamped >= len(chunks)
    assert node.audio.lag.episodes >= 1 and node.audio.stats['skipped'] > 0   # (a loaded
    # host may also leave the fresh part behind: more episodes)
    fresh = [c for c in labels[n0:] if c.start_s > t - 1.0]
    assert fresh and fresh[0].first == 0                          # a new stream at the present
