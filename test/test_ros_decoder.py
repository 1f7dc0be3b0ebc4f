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

"""decoder_node with the real rclpy: the same motion as the core, gaps, bad input, parameters.

The reference is the core itself: LiveDecoder fed the same labels (the gap filled with the
last label, as the node documents) and retargeted at once.
"""

import json
import os
import time

import numpy as np
import pytest

from rosutil import ros_context, Spinner, yaml_parameters  # skips without rclpy

from rclpy.parameter import Parameter  # noqa: E402, I100
from std_msgs.msg import Float64MultiArray, Int32MultiArray, String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

pytestmark = pytest.mark.ros
#: Topics of this run under their own namespace: concurrent runs may share a domain.
NS = f'/test_{os.getpid()}'
START = 2000.0


@pytest.fixture(scope='module')
def prosody(sentence_wav):
    """Labels and envelope of the espeak sentence from the core's LiveProsody."""
    from gesture_synth.audio.io import load_audio
    from gesture_synth.synthesis.live import LiveProsody, split_lag
    from gesture_synth.synthesis.synthesizer import Synthesizer
    y, _ = load_audio(sentence_wav)
    live = LiveProsody(Synthesizer.load(None).model, split_lag(0.85)[0])
    labels, envelope = live.push(y)
    return np.asarray(labels + live.flush()), np.asarray(envelope)


def _graph(ctx, **params):
    import rclpy
    from gesture_synth.nodes.decoder_node import DecoderNode
    from gesture_synth.nodes.bridge.qos import PROSODY_QOS, TRAJECTORY_QOS
    node = DecoderNode(context=ctx, namespace=NS, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
    trajs, phrases = [], []
    probe.create_subscription(JointTrajectory, 'gesture_trajectory', trajs.append,
                              TRAJECTORY_QOS)
    probe.create_subscription(String, 'gesture_phrases',
                              lambda m: phrases.append(json.loads(m.data)), TRAJECTORY_QOS)
    labels = probe.create_publisher(Int32MultiArray, 'prosody_labels', PROSODY_QOS)
    env = probe.create_publisher(Float64MultiArray, 'rhythm_envelope', PROSODY_QOS)
    return node, probe, labels, env, trajs, phrases


def _absolute(trajs, start_s):
    """Concatenate JointTrajectory messages into (times from start_s, positions)."""
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    times, rows = [], []
    for m in trajs:
        traj, stamp = msg_to_trajectory(m)
        for t, row in zip(stamp + traj.times - start_s, traj.positions):
            if times and t <= times[-1] + 1e-6:
                continue                     # the join point repeats the last one
            times.append(t)
            rows.append(row)
    return np.array(times), np.array(rows)


def _wait_subscribed(spin, *pubs):
    assert spin.wait_for(lambda: all(p.get_subscription_count() for p in pubs))


def test_same_motion_as_the_core_with_a_gap_filled(prosody):
    from gesture_synth.synthesis.live import LiveDecoder
    from gesture_synth.nodes.messages import envelope_to_msg, labels_to_msg
    labels, envelope = prosody
    gap = (100, 110)                                     # frames 100..109 are lost
    with ros_context() as ctx:
        node, probe, lab_pub, env_pub, trajs, phrases = _graph(ctx)
        with Spinner(ctx, node, probe) as spin:
            _wait_subscribed(spin, lab_pub, env_pub)
            env_pub.publish(envelope_to_msg(0, 80.0, START, envelope))
            time.sleep(0.2)
            for first in range(0, len(labels), 5):
                if gap[0] <= first < gap[1]:
                    continue
                lab_pub.publish(labels_to_msg(first, START, labels[first:first + 5]))
                time.sleep(0.002)
            bad = labels_to_msg(len(labels), START, [1, 2])
            bad.layout.data_offset = 0                    # not the layout
            lab_pub.publish(bad)
            lab_pub.publish(labels_to_msg(len(labels), START, []))    # end of stream
            assert spin.wait_for(lambda: node.start_s is None and node.stats['streams'] == 1
                                 and node.stats['frames'] == len(labels), timeout_s=20.0)
            n = len(trajs)
            assert spin.wait_for(lambda: len(trajs) == node.out.n_published
                                 and len(phrases) == node.out.n_phrases, timeout_s=5.0)
    assert node.stats['gaps'] == 1 and node.stats['bad_messages'] == 1 and n > 3
    filled = labels.copy()
    filled[gap[0]:gap[1]] = labels[gap[0] - 1]
    synth = node.synth
    ref = LiveDecoder(synth.model, synth.realiser, node.decode_lag, keep_s=1.0,
                      rest_in_pauses=synth.rest_in_pauses)
    head = ref.push(filled, envelope)
    tail = ref.flush(end_s=len(labels) * 0.025)
    want_t = np.concatenate([head.times, tail.times])
    want = node.out.retarget.apply(type(head)(head.joint_names, want_t, np.concatenate(
        [head.positions, tail.positions])))
    got_t, got = _absolute(trajs, START + 1.0)             # stamps = start + t + lag_s
    assert list(trajs[0].joint_names) == want.joint_names
    np.testing.assert_allclose(got_t, want.times, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got, want.positions, rtol=0, atol=1e-9)
    # every committed phrase is published once, in order, covering the stream
    assert [(p['start_s'], p['duration_s']) for p in phrases] == [
        pytest.approx((s * 0.025, k * 0.025)) for _, s, k in ref.segments]
    names = synth.model.class_names
    assert [p['class'] for p in phrases] == [names[s] for s, _, _ in ref.segments]


def test_a_new_stream_restarts_the_decoder(prosody):
    from gesture_synth.nodes.messages import envelope_to_msg, labels_to_msg
    labels, envelope = prosody
    labels = labels[:120]
    with ros_context() as ctx:
        node, probe, lab_pub, env_pub, trajs, _ = _graph(ctx)
        with Spinner(ctx, node, probe) as spin:
            _wait_subscribed(spin, lab_pub, env_pub)
            for start in (START, START + 10.0):
                env_pub.publish(envelope_to_msg(0, 80.0, start, envelope[:240]))
                for first in range(0, len(labels), 10):
                    lab_pub.publish(labels_to_msg(first, start, labels[first:first + 10]))
            assert spin.wait_for(lambda: node.stats['streams'] == 2
                                 and node.stats['frames'] == 2 * len(labels), timeout_s=20.0)
            stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in trajs]
    assert node.stats['gaps'] == 0
    assert min(stamps) >= START + 1.0 - 1e-6
    assert any(s >= START + 11.0 - 1e-6 for s in stamps)    # the second stream, own clock


def test_parameters_from_the_yaml_and_live_changes():
    params, overrides = yaml_parameters('decoder_node')
    with ros_context() as ctx:
        from gesture_synth.nodes.decoder_node import DecoderNode
        node = DecoderNode(context=ctx, namespace=NS, parameter_overrides=overrides)
        try:
            for k, v in params.items():
                assert node.get_parameter(k).value == v, k
            for name, value in (('alpha', 1.5), ('beta', -0.1), ('amplitude', 2.5),
                                ('lag_s', 2.0), ('model', 'x.npz'), ('urdf', 'x.urdf')):
                result, = node.set_parameters([Parameter(name, value=value)])
                assert not result.successful, name
                assert result.reason, name
            result = node.set_parameters_atomically([Parameter('alpha', value=0.3),
                                                     Parameter('beta', value=0.9),
                                                     Parameter('amplitude', value=1.5)])
            assert result.successful
            assert (node.synth.alpha, node.synth.beta, node.synth.amplitude) == (0.3, 0.9, 1.5)
        finally:
            node.destroy_node()
        from rclpy.exceptions import ParameterException
        with pytest.raises(ParameterException, match='alpha'):
            DecoderNode(context=ctx, namespace=NS,
                        parameter_overrides=[Parameter('alpha', value=1.5)])


@pytest.mark.parametrize('params, expected', [
    ({}, (True, True, True, None)),
    ({'paper': True}, (False, False, False, 1.0)),
    ({'paper': True, 'rest_in_pauses': True}, (True, False, False, 1.0)),
    ({'align_beats': 'false', 'split_phrases': False}, (True, False, False, None)),
])
def test_the_rules_are_switched_by_parameters(params, expected):
    from gesture_synth.model.gesture_model import GestureModel
    fitted = GestureModel.load(None).hsmm.emission_weight
    with ros_context() as ctx:
        from gesture_synth.nodes.decoder_node import DecoderNode
        node = DecoderNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        try:
            s = node.synth
            weight = expected[3] if expected[3] is not None else fitted
            assert (s.rest_in_pauses, s.align_beats, s.split_phrases,
                    s.model.hsmm.emission_weight) == expected[:3] + (weight,)
        finally:
            node.destroy_node()
        from rclpy.exceptions import ParameterException
        with pytest.raises((ParameterException, ValueError), match='rest_in_pauses'):
            DecoderNode(context=ctx, namespace=NS,
                        parameter_overrides=[Parameter('rest_in_pauses', value='maybe')])
