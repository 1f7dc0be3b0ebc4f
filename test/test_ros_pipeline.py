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

"""gesture_pipeline with the real rclpy: both timings give what the core gives.

Live: the same samples as LiveSynthesizer on the whole (resampled) file, stamped start +
t + lag_s. Utterance: one trajectory equal to Synthesizer.plan of the utterance.
"""

import json
import os
import time

import numpy as np
import pytest
import soundfile

from rosutil import require_audio_msgs, ros_context, Spinner, yaml_parameters

from rclpy.parameter import Parameter  # noqa: E402, I100
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

pytestmark = pytest.mark.ros
#: Topics of this run under their own namespace: concurrent runs may share a domain.
NS = f'/test_{os.getpid()}'


def _run(wav, **params):
    """Publish wav as 20 ms AudioDataStamped chunks into a gesture_pipeline; collect output.

    The chunks are stamped from ROS time on (a stamp far from it would be re-stamped);
    returns the node, trajectories, phrases, samples, rate and that first stamp.
    """
    msgs = require_audio_msgs()
    import rclpy
    from gesture_synth.nodes.pipeline_node import PipelineNode
    from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, LATCHED_QOS, TRAJECTORY_QOS
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    y, rate = soundfile.read(wav, dtype='int16')
    params.setdefault('new_stream_gap_s', 0.5)
    # sent faster than real time: a node a loaded host slows stays within a long lag (and
    # under the sentence's length, so that the live timing commits it in many pieces)
    params.setdefault('lag_s', 4.0)
    params.setdefault('end_idle_s', 0.5)
    with ros_context() as ctx:
        node = PipelineNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
        trajs, phrases = [], []
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', trajs.append,
                                  TRAJECTORY_QOS)
        probe.create_subscription(String, 'gesture_phrases',
                                  lambda m: phrases.append(json.loads(m.data)), TRAJECTORY_QOS)
        audio = probe.create_publisher(msgs.AudioDataStamped, 'audio', AUDIO_SUB_QOS)
        info = probe.create_publisher(msgs.AudioInfo, 'audio_info', LATCHED_QOS)
        info.publish(msgs.AudioInfo(channels=1, sample_rate=rate, sample_format='S16LE'))
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: node.audio.format is not None)

            def heard():                     # the best-effort match is made (empty = bad)
                audio.publish(msgs.AudioDataStamped())
                return node.audio.stats['bad_messages'] > 0
            assert spin.wait_for(heard, timeout_s=10.0, poll_s=0.05)
            time.sleep(0.2)
            n, start = int(0.02 * rate), node.get_clock().now().nanoseconds * 1e-9
            for k, i in enumerate(range(0, len(y), n)):
                m = msgs.AudioDataStamped()
                m.header.stamp = to_time_msg(start + i / rate)
                m.audio.data = np.ascontiguousarray(y[i:i + n], dtype='<i2').tobytes()
                # at most 50 chunks in flight: the best-effort queue (100) never overflows
                assert spin.wait_for(lambda: node.audio.stats['chunks'] >= k - 50)
                audio.publish(m)
                time.sleep(0.002)
            assert spin.wait_for(lambda: node.audio.stats['ended'] == 1, timeout_s=20.0)
            assert node.audio.stats['chunks'] == k + 1
            count, n_phrases = node.out.n_published, node.out.n_phrases
            assert spin.wait_for(lambda: len(trajs) == count and len(phrases) == n_phrases,
                                 timeout_s=5.0)
    x = np.asarray(y, dtype=np.float64) / 32768.0
    return node, trajs, phrases, x, rate, start


def _absolute(trajs, zero_s):
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    times, rows = [], []
    for m in trajs:
        traj, stamp = msg_to_trajectory(m)
        for t, row in zip(stamp + traj.times - zero_s, traj.positions):
            if times and t <= times[-1] + 1e-6:
                continue
            times.append(t)
            rows.append(row)
    return np.array(times), np.array(rows)


def test_live_timing_equals_the_core(sentence_wav):
    from gesture_synth.audio.io import resample
    from gesture_synth.synthesis.live import LiveSynthesizer
    node, trajs, phrases, x, rate, start = _run(sentence_wav)
    live = LiveSynthesizer(node.synth, node.budget_s)
    y = resample(x, rate, 16000)
    parts = [live.push(y), live.flush()]
    want_t = np.concatenate([p.times for p in parts])
    want = node.out.retarget.apply(type(parts[0])(parts[0].joint_names, want_t, np.concatenate(
        [p.positions for p in parts])))
    got_t, got = _absolute(trajs, start + node.lag_s)
    assert len(trajs) > 3
    assert node.voice is None                   # remember_voice is off: the next starts fresh
    np.testing.assert_allclose(got_t, want.times, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got, want.positions, rtol=0, atol=1e-4)
    assert [p['start_s'] for p in phrases] == pytest.approx(
        [s * 0.025 for _, s, _ in live.segments])


def test_the_live_timing_remembers_the_voice_when_asked(sentence_wav):
    node, trajs, *_ = _run(sentence_wav, remember_voice=True)
    assert len(trajs) > 3
    assert node.voice is not None and node.voice.norm is not None   # the next stream's start


def test_utterance_timing_plans_the_whole_utterance(sentence_wav):
    from gesture_synth.audio.io import resample
    node, trajs, phrases, x, rate, _ = _run(sentence_wav, timing='utterance')
    assert len(trajs) == 1 and node.stats['utterances'] == 1
    plan = node.synth.plan(resample(x, rate, 16000), 16000)
    want = node.out.retarget.apply(plan.trajectory)
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    got, _ = msg_to_trajectory(trajs[0])
    np.testing.assert_allclose(got.times, want.times - want.times[0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(got.positions, want.positions, rtol=0, atol=1e-4)
    assert [(p['start_s'], p['duration_s']) for p in phrases] == [
        pytest.approx((s * 0.025, k * 0.025)) for _, s, k in plan.segments]
    # the next utterance is planned after this one (speech_context)
    assert node.speech_context.duration_s == pytest.approx(len(x) / rate, abs=0.03)


def test_parameters_of_the_yaml_are_accepted_and_bad_ones_refused():
    require_audio_msgs()
    from gesture_synth.nodes.pipeline_node import PipelineNode
    params, overrides = yaml_parameters('gesture_pipeline')
    with ros_context() as ctx:
        node = PipelineNode(context=ctx, namespace=NS, parameter_overrides=overrides)
        try:
            for k, v in params.items():
                assert node.get_parameter(k).value == v, k
            for name, value in (('alpha', 1.5), ('timing', 'utterance'), ('lag_s', 0.5)):
                result, = node.set_parameters([Parameter(name, value=value)])
                assert not result.successful and result.reason, name
            result, = node.set_parameters([Parameter('amplitude', value=0.5)])
            assert result.successful and node.synth.amplitude == 0.5
        finally:
            node.destroy_node()
        with pytest.raises(ValueError, match='timing'):
            PipelineNode(context=ctx, namespace=NS,
                         parameter_overrides=[Parameter('timing', value='batch')])
