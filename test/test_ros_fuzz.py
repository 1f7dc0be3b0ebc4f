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

"""A seeded fuzz of every subscriber node with the real rclpy, quick enough for CI.

Each node gets a few hundred adversarial messages (the crash cases of issue 12 among them:
indices of 1e12, 1e15, 1e300 and 2**31 - 6, a stamp of 2147483647.999999999, NaN samples,
a long chunk after an audio_info of 1 kHz, 25,000-point trajectories, servo commands with
unknown names, NaN and mismatched lengths), then one valid stream: the node must still be
spinning and must answer that stream correctly.
"""

import os
import time

import numpy as np
import pytest

from rosutil import require_audio_msgs, ros_context, Spinner  # skips without rclpy

import fuzz_messages as fz  # noqa: E402, I100 (the generator the benchmark shares)
from rclpy.parameter import Parameter  # noqa: E402, I100
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, Int32MultiArray, MultiArrayLayout  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

pytestmark = pytest.mark.ros
NS = f'/fuzz_{os.getpid()}'
N_MESSAGES = 300


def _alive(spin) -> bool:
    return spin._thread.is_alive()


# -- decoder_node ----------------------------------------------------------------------------
def test_decoder_node_survives_a_fuzz_and_decodes_the_next_stream(rng):
    import rclpy
    from gesture_synth.nodes.decoder_node import DecoderNode
    from gesture_synth.nodes.messages import envelope_to_msg, labels_to_msg
    from gesture_synth.nodes.bridge.qos import PROSODY_QOS, TRAJECTORY_QOS
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    with ros_context() as ctx:
        node = DecoderNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter('warn_period_s', value=0.0)])
        probe = rclpy.create_node('fuzz_probe', context=ctx, namespace=NS)
        trajs = []
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', trajs.append,
                                  TRAJECTORY_QOS)
        lab = probe.create_publisher(Int32MultiArray, 'prosody_labels', PROSODY_QOS)
        env = probe.create_publisher(Float64MultiArray, 'rhythm_envelope', PROSODY_QOS)
        n_labels = int(node.synth.model.hsmm.n_labels)
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: lab.get_subscription_count()
                                 and env.get_subscription_count())
            pubs = {'prosody_labels': lab, 'rhythm_envelope': env}
            for topic, m in fz.decoder_crash_cases():         # the crash cases of the issue
                pubs[topic].publish(m)
            for k in range(N_MESSAGES):
                topic, m = fz.decoder_fuzz(rng, n_labels)
                pubs[topic].publish(m)
                if k % 50 == 0:
                    time.sleep(0.05)
            assert spin.wait_for(lambda: node.stats['bad_messages'] > N_MESSAGES / 3, 10.0)
            assert _alive(spin)
            start = 7000.0
            streams = node.stats['streams']
            labels = rng.integers(0, n_labels, size=240)       # 6 s of a valid stream
            env.publish(envelope_to_msg(0, 80.0, start, np.abs(rng.normal(0, 1, 480))))
            time.sleep(0.1)
            for first in range(0, len(labels), 5):
                lab.publish(labels_to_msg(first, start, labels[first:first + 5]))
                time.sleep(0.002)
            lab.publish(labels_to_msg(len(labels), start, []))

            def ends():                                        # (fuzz streams end before it)
                new = [(traj, stamp) for traj, stamp in map(msg_to_trajectory, list(trajs))
                       if stamp >= start]
                return [stamp + traj.times[-1] for traj, stamp in new]
            # the motion covers the stream (6 s; the decoder commits it all at the end)
            assert spin.wait_for(lambda: len(ends()) > 2 and max(ends()) > start + 4.0,
                                 timeout_s=30.0)
            assert node.stats['streams'] > streams
            assert _alive(spin)


# -- prosody_node ----------------------------------------------------------------------------
def test_prosody_node_survives_a_fuzz_and_labels_the_next_stream(rng, sentence_wav):
    import rclpy
    import soundfile
    msgs = require_audio_msgs()
    from gesture_synth.audio.io import MIN_RATE_HZ
    from gesture_synth.nodes.messages import msg_to_labels
    from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, LATCHED_QOS, PROSODY_QOS
    from gesture_synth.nodes.prosody_node import ProsodyNode
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    y, rate = soundfile.read(sentence_wav, dtype='int16')
    with ros_context() as ctx:
        # the valid stream must not end on wall time when a loaded machine stalls this
        # sender: end_idle_s (under lag_s, at most 10 s) far beyond any stall
        node = ProsodyNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter('new_stream_gap_s', value=3.0), Parameter('warn_period_s', value=0.0),
            Parameter('lag_s', value=10.0), Parameter('end_idle_s', value=9.0)])
        probe = rclpy.create_node('fuzz_probe', context=ctx, namespace=NS)
        labels = []
        probe.create_subscription(Int32MultiArray, 'prosody_labels',
                                  lambda m: labels.append(msg_to_labels(m)), PROSODY_QOS)
        audio = probe.create_publisher(msgs.AudioDataStamped, 'audio', AUDIO_SUB_QOS)
        info = probe.create_publisher(msgs.AudioInfo, 'audio_info', LATCHED_QOS)
        stats = node.audio.stats
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: audio.get_subscription_count()
                                 and info.get_subscription_count()
                                 and node._labels_pub.get_subscription_count())

            def send(m):
                handled = stats['chunks'] + stats['bad_messages']
                audio.publish(m)
                spin.wait_for(lambda: stats['chunks'] + stats['bad_messages'] > handled, 2.0)

            for topic, m in fz.prosody_crash_cases(rng, msgs):    # the cases of the issue
                if topic == 'audio':
                    send(m)
                else:                                  # (refused under 4 kHz)
                    bad = stats['bad_messages']
                    info.publish(m)
                    want = (m.sample_rate, m.channels, m.sample_format)
                    assert spin.wait_for(lambda: node.audio.format == want
                                         or stats['bad_messages'] > bad)
                    assert (node.audio.format == want) == (m.sample_rate >= MIN_RATE_HZ)
            for k in range(N_MESSAGES):
                topic, m = fz.prosody_fuzz(rng, msgs)
                if topic == 'audio':
                    send(m)
                else:
                    info.publish(m)
            assert _alive(spin)
            f32 = (y / 32768.0).astype('<f4')
            f32[len(f32) // 5] = np.nan                         # one NaN early in the stream
            info.publish(msgs.AudioInfo(sample_rate=rate, channels=1, sample_format='F32LE',
                                        coding_format='wave'))
            assert spin.wait_for(lambda: node.audio.format == (rate, 1, 'F32LE'))
            # (a new format: a new stream), stamped on ROS time: far from it would be re-stamped
            start, n = node.get_clock().now().nanoseconds * 1e-9, int(round(0.02 * rate))
            dropouts = stats['dropouts']
            for i in range(0, len(f32), n):
                m = msgs.AudioDataStamped()
                m.header.stamp = to_time_msg(start + i / rate)
                m.audio.data = f32[i:i + n].tobytes()
                send(m)
            m = msgs.AudioDataStamped()                         # a jump ends the stream
            m.header.stamp = to_time_msg(start + 30.0)
            m.audio.data = f32[:n].tobytes()
            send(m)
            assert spin.wait_for(lambda: any(c.end and abs(c.start_s - start) < 1e-6
                                             for c in labels), timeout_s=10.0)
            assert _alive(spin)
    assert stats['dropouts'] == dropouts + 1
    ours = [c for c in labels if abs(c.start_s - start) < 1e-6]
    body = [c for c in ours if not c.end]
    firsts = np.array([c.first for c in body])
    assert firsts[0] == 0
    assert np.array_equal(firsts[1:], np.cumsum([len(c.labels) for c in body])[:-1])
    # the labels of the whole stream, as the core gives them for the audio with a zero there
    from gesture_synth.audio.io import resample
    from gesture_synth.synthesis.live import LiveProsody
    x = np.nan_to_num(f32.astype(np.float64))
    ref = LiveProsody(node.synth.model, node.label_lag)
    want = ref.push(resample(x, rate, 16000))[0] + ref.flush()
    got = np.concatenate([c.labels for c in body])
    assert len(got) == len(want)
    assert np.mean(got == np.asarray(want)) > 0.99


# -- player_node -----------------------------------------------------------------------------
def test_player_node_survives_a_fuzz_and_plays_the_next_trajectory(rng):
    import rclpy
    from gesture_synth.nodes.player_node import PlayerNode
    from gesture_synth.nodes.bridge.conversions import to_duration_msg, to_time_msg
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, TRAJECTORY_QOS
    import pathlib
    urdf = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'
    with ros_context() as ctx:
        player = PlayerNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter('urdf', value=str(urdf)), Parameter('warn_period_s', value=0.0)])
        probe = rclpy.create_node('fuzz_probe', context=ctx, namespace=NS)
        states = []
        probe.create_subscription(JointState, 'joint_states', states.append, JOINT_STATE_QOS)
        pub = probe.create_publisher(JointTrajectory, 'gesture_trajectory', TRAJECTORY_QOS)
        names = player.player.joint_names
        lower, upper = player.player.lower, player.player.upper
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: pub.get_subscription_count() and states)
            for k in range(N_MESSAGES):
                pub.publish(fz.bad_trajectory(rng, names, player._now_s()))
                if k % 20 == 0:
                    time.sleep(0.02)
            time.sleep(0.3)
            assert _alive(spin)
            j = int(np.argmax(upper - lower))
            goal = lower[j] + 0.7 * (upper[j] - lower[j])
            msg = JointTrajectory()
            start = player._now_s() + 0.3
            msg.header.stamp = to_time_msg(start)
            msg.joint_names = [names[j]]
            for k in range(100):                              # 2.5 s, at the goal from 0.5 s
                q = player.player.rest[j] + (goal - player.player.rest[j]) * min(1.0, k / 20)
                msg.points.append(JointTrajectoryPoint(
                    positions=[float(q)], time_from_start=to_duration_msg(0.025 * k)))
            pub.publish(msg)

            def at_goal():
                return any(abs(s.position[j] - goal) < 1e-6 for s in states[-20:])
            assert spin.wait_for(at_goal, timeout_s=10.0)
            assert _alive(spin)
    pos = np.array([s.position for s in states])
    assert np.all(np.isfinite(pos))
    assert np.all(pos >= lower - 1e-9) and np.all(pos <= upper + 1e-9)


# -- the checks themselves: one line naming the field ----------------------------------------
@pytest.mark.parametrize('data, match', [
    ([2 ** 31 - 6, 2000, 0, 1], r'data\[0\] \(first frame\) = 2147483642 is beyond a 24 h'),
    ([-1, 2000, 0, 1], r'data\[0\] \(first frame\) = -1'),
    ([0, 2000, 10 ** 9, 1], r'data\[2\] \(nanosec\)'),
    ([0, 2 ** 31 - 1, 0, 1], r'data\[1:3\] \(stream start\) = 2147483647.000000000 s is not'),
    ([0, 2000, 0, -3], r'has the label -3'),
])
def test_bad_label_headers_are_named(data, match):
    from gesture_synth.errors import ParameterError
    from gesture_synth.nodes.messages import msg_to_labels
    with pytest.raises(ParameterError, match=match):
        msg_to_labels(fz.int32_array(data))


@pytest.mark.parametrize('data, match', [
    ([1e12, 80.0, 2000.0, 0.5], r'data\[0\] \(first sample\) = 1e\+12 is beyond'),
    ([1e300, 80.0, 2000.0], r'data\[0\] \(first sample\) = 1e\+300'),
    ([0.0, 81.0, 2000.0], r'data\[1\] \(rate\) = 81 Hz; the envelope runs at 80 Hz'),
    ([0.0, 80.0, -1.0], r'data\[2\] \(stream start\) = -1.000000000 s'),
    ([0.0, 80.0, 2000.0, float('nan')], 'all finite'),
])
def test_bad_envelope_headers_are_named(data, match):
    from gesture_synth.errors import ParameterError
    from gesture_synth.nodes.messages import msg_to_envelope
    with pytest.raises(ParameterError, match=match):
        msg_to_envelope(Float64MultiArray(layout=MultiArrayLayout(data_offset=3), data=data))


def test_the_envelope_feed_never_fills_more_than_its_bound():
    from gesture_synth.nodes.messages import EnvelopeChunk, EnvelopeFeed, MAX_FILL
    feed = EnvelopeFeed(2000.0, 0)
    assert feed.add(EnvelopeChunk(10, 80.0, 2000.0, np.ones(5))) == 10
    assert len(feed.take()) == 15
    feed.add(EnvelopeChunk(6_000_000, 80.0, 2000.0, np.ones(5)))    # a jump: resync
    assert len(feed.take()) == 5 and feed.next == 6_000_005
    feed.restart(0)                                                   # labels far behind
    assert len(feed.take()) == 0 and feed.next == 0
    feed.add(EnvelopeChunk(MAX_FILL, 80.0, 2000.0, np.ones(1)))
    assert len(feed.take()) == MAX_FILL + 1


def test_stamps_up_to_the_bound_fit_the_int32_header():
    from gesture_synth.errors import ParameterError
    from gesture_synth.nodes.messages import labels_to_msg, MAX_STAMP_S, msg_to_labels
    chunk = msg_to_labels(labels_to_msg(7, MAX_STAMP_S - 1e-10, [1, 2]))
    assert chunk.start_s == pytest.approx(MAX_STAMP_S, abs=1e-6) and chunk.first == 7
    with pytest.raises(ParameterError, match=r'stream start = 2147483648.000000000 s is not'):
        labels_to_msg(0, 2147483647.999999999, [1])


# -- dynamixel_arms --------------------------------------------------------------------------
def test_dynamixel_node_survives_a_fuzz_and_follows_the_next_command(rng):
    import rclpy
    from rclpy.lifecycle import TransitionCallbackReturn as R
    from gesture_synth.robot.dynamixel.config import load_config
    from gesture_synth.robot.dynamixel.driver import rad_to_tick
    from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
    from gesture_synth.nodes.dynamixel_node import DynamixelArmNode
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS
    import pathlib
    yaml = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'dynamixel.yaml'
    config = load_config(yaml)
    names = list(config.names)
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        node = DynamixelArmNode(context=ctx, namespace=NS, parameter_overrides=[
            Parameter('port', value=emu.device), Parameter('latency_timer_ms', value=100.0),
            Parameter('watchdog_s', value=30.0)])
        probe = rclpy.create_node('fuzz_probe', context=ctx, namespace=NS)
        pub = probe.create_publisher(JointState, 'joint_states', JOINT_STATE_QOS)
        with Spinner(ctx, node, probe) as spin:
            assert node.trigger_configure() == R.SUCCESS
            assert node.trigger_activate() == R.SUCCESS
            assert spin.wait_for(lambda: pub.get_subscription_count())
            for k in range(N_MESSAGES):
                pub.publish(fz.bad_command(rng, names))
            time.sleep(0.3)
            assert _alive(spin) and node.supervisor.mode == 'following'
            goal = {'left_elbow': 1.2, 'right_shoulder_roll': 0.8}
            elbow = config.joint('left_elbow')

            def reached():
                pub.publish(JointState(name=list(goal), position=list(goal.values())))
                return emu.read_field(4, 'goal_position') == rad_to_tick(elbow, 1.2)
            assert spin.wait_for(reached, 20.0, poll_s=0.02)
            assert node.trigger_deactivate() == R.SUCCESS
            assert not any(emu.torque(j.dxl_id) for j in config.joints)
            assert node.trigger_cleanup() == R.SUCCESS
            assert _alive(spin)
    for j in config.joints:
        lo, hi = sorted((rad_to_tick(j, j.lower), rad_to_tick(j, j.upper)))
        log = np.array(emu.servos[j.dxl_id].goal_log)
        assert lo <= log.min() and log.max() <= hi
        steps = np.abs(np.diff(log)) / j.info.ticks_per_rad
        assert steps.max() <= j.max_velocity * config.command_period_s + 1.5 / 651
