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

"""speech_gestures with the real rclpy: the say action end to end, into player_node.

goal -> audio + gesture_trajectory (same start stamp) -> joint_states -> result; a second
goal queued behind the first; cancel stops the audio and blends the arms to rest. Times are
compared as stamps, never as wall-clock durations.
"""

import pathlib
import shutil

import numpy as np
import pytest

from gesture_synth.robot.kinematics import joint_limits

from rosutil import (require_audio_msgs, ros_context, Spinner,  # skips without rclpy
                     yaml_parameters)

from rclpy.executors import MultiThreadedExecutor  # noqa: E402, I100
from rclpy.parameter import Parameter  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                                  reason='espeak-ng is not installed')]
URDF = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'


def _interfaces():
    require_audio_msgs()
    return pytest.importorskip('gesture_synth_interfaces.action',
                               reason='gesture_synth_interfaces is not built: run '
                                      'scripts/setup_ros.sh')


class MultiSpinner(Spinner):
    """Spinner with a multi-threaded executor (the node plans while it plays)."""

    def __init__(self, ctx, *nodes):
        super().__init__(ctx, *nodes)
        self.executor = MultiThreadedExecutor(num_threads=12, context=ctx)
        for node in self.nodes:
            self.executor.add_node(node)


def _t(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _key(stamp) -> tuple:
    return (stamp.sec, stamp.nanosec)


def _probe_class():
    from rclpy.node import Node

    class Probe(Node):
        """A node that destroys its action clients with itself.

        rclpy's destroy_node leaves action clients (waitables) to the garbage collector; one
        collected after its context's shutdown blocked for good inside Fast DDS (a later
        test's import hung the whole run in CI).
        """

        def own(self, client):
            self.__dict__.setdefault('_owned', []).append(client)
            return client

        def destroy_node(self):
            for client in self.__dict__.pop('_owned', []):
                client.destroy()
            return super().destroy_node()
    return Probe


def _probe(name, *, context):
    return _probe_class()(name, context=context)


class Graph:
    """speech_gestures + player_node + a probe with an action client and recorders."""

    def __init__(self, ctx, **params):
        from rclpy.action import ActionClient
        from rclpy.qos import QoSProfile
        from audio_common_msgs.msg import AudioDataStamped
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Empty, String
        from trajectory_msgs.msg import JointTrajectory
        from gesture_synth.nodes.player_node import PlayerNode
        from gesture_synth.nodes.bridge.qos import AUDIO_QOS, JOINT_STATE_QOS, TRAJECTORY_QOS
        from gesture_synth.nodes.say_node import SpeechGestures
        Say = _interfaces().Say
        self.Say = Say
        defaults = {'urdf': str(URDF), 'blend_s': 0.3, 'gap_s': 0.2, 'lead_s': 0.3}
        defaults.update(params)
        self.say = SpeechGestures(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in defaults.items()])
        self.player = PlayerNode(context=ctx, parameter_overrides=[
            Parameter('urdf', value=str(URDF)), Parameter('publish_rate_hz', value=50.0)])
        self.probe = _probe('say_probe', context=ctx)
        self.audio, self.trajectories, self.states, self.feedback = [], [], [], []
        # a deep queue for the audio too: at AUDIO_QOS's depth (100 chunks, 2 s) a probe that
        # a loaded CI host stalled lost 10 chunks of a goal once
        deep_audio = QoSProfile(depth=2000, reliability=AUDIO_QOS.reliability,
                                history=AUDIO_QOS.history)
        self.probe.create_subscription(AudioDataStamped, 'audio', self.audio.append,
                                       deep_audio)
        self.probe.create_subscription(JointTrajectory, 'gesture_trajectory',
                                       self.trajectories.append, TRAJECTORY_QOS)
        # the probe analyses every tick, so it keeps a deep queue: the nodes and the probe
        # share this process, and a stall of its executor must not drop ticks it has heard
        deep = QoSProfile(depth=1000, reliability=JOINT_STATE_QOS.reliability,
                          history=JOINT_STATE_QOS.history)
        self.probe.create_subscription(JointState, 'joint_states', self.states.append, deep)
        self.text_pub = self.probe.create_publisher(String, 'say_text', TRAJECTORY_QOS)
        self.cancel_pub = self.probe.create_publisher(Empty, 'say_cancel', TRAJECTORY_QOS)
        self.client = self.probe.own(ActionClient(self.probe, Say, 'say'))
        self.nodes = (self.say, self.player, self.probe)

    def send(self, spin, text='', **fields):
        goal = self.Say.Goal(text=text, **fields)
        fut = self.client.send_goal_async(goal, feedback_callback=self.feedback.append)
        assert spin.wait_for(fut.done, 30.0)
        handle = fut.result()
        assert handle.accepted
        return handle, handle.get_result_async()

    def samples(self, result) -> int:
        """Return how many audio samples arrived within an utterance's stamps."""
        t0 = _t(result.start)
        return sum(len(c.audio.data) for c in self.chunks_between(t0, t0 + result.duration_s)
                   ) // 2

    def chunks_between(self, t0, t1):
        return [m for m in list(self.audio) if t0 - 1e-9 <= _t(m.header.stamp) < t1]


def _ready(spin, g):
    assert spin.wait_for(lambda: g.client.server_is_ready() and len(g.states) >= 3
                         and g.say._traj_pub.get_subscription_count() >= 2, 20.0)


def test_goal_to_audio_and_joint_states_same_stamp_then_a_queued_goal():
    gap_s = 0.6         # long enough for a rest between the goals that a loaded host ticks in
    with ros_context() as ctx:
        g = Graph(ctx, gap_s=gap_s)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            idle = np.array(g.states[-1].position)
            _, res_a = g.send(spin, 'Hello, I am your robot.')
            _, res_b = g.send(spin, 'Nice to meet you.')
            assert spin.wait_for(lambda: res_a.done() and res_b.done(), 30.0)
            b = res_b.result().result
            assert spin.wait_for(lambda: _t(g.states[-1].header.stamp) > _t(b.start)
                                 + b.duration_s + 0.5, 10.0)
            spin.wait_for(lambda: g.samples(b) >= round(b.duration_s * g.say.rate), 5.0)
    a, b = res_a.result().result, res_b.result().result
    assert a.done and not a.cancelled and b.done, (a.message, b.message)
    # both were said, so the next goal is planned after them (speech_context)
    assert g.say.planner.context.duration_s == pytest.approx(a.duration_s + b.duration_s,
                                                             abs=0.06)
    rate = g.say.rate
    for r in (a, b):
        chunks = g.chunks_between(_t(r.start), _t(r.start) + r.duration_s)
        assert _key(chunks[0].header.stamp) == _key(r.start)      # first audio sample
        traj = [m for m in g.trajectories if _key(m.header.stamp) == _key(r.start)]
        assert len(traj) == 1                                      # first motion sample
        assert _t(traj[0].points[0].time_from_start) == 0.0
        samples = sum(len(c.audio.data) for c in chunks) // 2
        assert samples == pytest.approx(r.duration_s * rate, abs=1)   # all of it, once
    # the second goal starts after the first one ends (plus the rest gap)
    assert _t(b.start) >= _t(a.start) + a.duration_s + gap_s - 1e-6
    # joint_states: rest before the start stamp, moving from the first tick after it
    stamps = np.array([_t(m.header.stamp) for m in g.states])
    pos = np.array([m.position for m in g.states])
    moved = np.abs(pos - idle).max(axis=1) > 0
    before = stamps < _t(a.start)
    assert not moved[before].any()
    # ... and from its start on, the player follows the trajectory by its stamps: the pose at
    # the first ticks is the trajectory sampled at (tick stamp - start stamp), or, where that
    # is more than a tick away at the URDF velocity (the player's limit), a step toward it
    traj = [m for m in g.trajectories if _key(m.header.stamp) == _key(a.start)][0]
    t_pts = np.array([_t(p.time_from_start) for p in traj.points])
    q_pts = np.array([p.positions for p in traj.points])
    names = list(g.states[0].name)
    cols = [names.index(n) for n in traj.joint_names]
    velocity = np.array([joint_limits(str(URDF))[n][2] for n in traj.joint_names])
    early = np.flatnonzero((stamps >= _t(a.start)) & (stamps < _t(a.start) + 0.3))
    assert len(early) >= 2
    tick = 1.0 / 50.0                                              # publish_rate_hz
    for k in early:
        if stamps[k] - stamps[k - 1] > 1.5 * tick:   # a tick not received: its pose unknown
            continue
        want = np.array([np.interp(stamps[k] - _t(a.start), t_pts, q_pts[:, j])
                         for j in range(len(cols))])
        step = velocity * tick
        ahead, moved_by = want - pos[k - 1][cols], pos[k][cols] - pos[k - 1][cols]
        assert np.all(np.abs(moved_by) <= step + 1e-6)               # never over the limit
        assert np.all(ahead * moved_by >= -1e-12)                     # toward the trajectory
        assert np.all(np.abs(want - pos[k][cols]) <= np.abs(ahead) + 1e-9)
        near = np.abs(ahead) <= 0.25 * step                           # reachable in a tick:
        np.testing.assert_allclose(pos[k][cols][near], want[near], atol=1e-6)   # exactly on it
    assert moved[early].any()
    between = (stamps > _t(a.start) + a.duration_s + 1e-3) & (stamps < _t(b.start) - 1e-3)
    # rest between the two: the arm only returns to rest there (on a loaded host the velocity
    # limit may leave it still arriving when the first utterance's trajectory has ended)
    off = np.abs(pos - idle).max(axis=1)
    assert between.any() and np.all(np.diff(off[between]) <= 1e-9)
    assert np.abs(np.diff(pos, axis=0)).max() < 0.15               # never a jump
    assert any(f.feedback.state == 'playing' and 0 < f.feedback.progress < 1
               for f in g.feedback)
    assert any(f.feedback.state == 'queued' for f in g.feedback)


def test_cancel_stops_the_audio_and_blends_to_rest():
    from action_msgs.msg import GoalStatus
    with ros_context() as ctx:
        g = Graph(ctx)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            idle = np.array(g.states[-1].position)
            handle, res = g.send(spin, 'This is a long sentence that will not be said to its '
                                       'end, because it is cancelled in the middle.')
            assert spin.wait_for(lambda: any(f.feedback.progress > 0.25 for f in g.feedback),
                                 30.0)
            cancel = handle.cancel_goal_async()
            assert spin.wait_for(lambda: res.done(), 10.0) and cancel.done()
            out = res.result()
            end = _t(out.result.start) + out.result.duration_s
            assert spin.wait_for(lambda: _t(g.states[-1].header.stamp) > end + 1.0, 15.0)
    assert out.status == GoalStatus.STATUS_CANCELED
    assert out.result.cancelled and not out.result.done
    start = _t(out.result.start)
    assert len(g.trajectories) == 2
    blend = g.trajectories[1]
    t_cancel = _t(blend.header.stamp)
    assert start < t_cancel < end
    first, last = (np.array(p.positions) for p in (blend.points[0], blend.points[-1]))
    rest = g.say.queue.rest                                        # the arms' rest pose
    assert np.abs(first - rest).max() > 1e-3                       # from where the arms were
    np.testing.assert_allclose(last, rest, atol=1e-12)             # to rest
    assert _t(blend.points[-1].time_from_start) >= 0.3 - 1e-9                # blend_s or more
    chunks = g.chunks_between(start, end + 1.0)
    rate = g.say.rate
    stop = max(_t(c.header.stamp) + len(c.audio.data) / 2 / rate for c in chunks)
    assert stop <= t_cancel + 1.0 / rate + 1e-6        # the audio stopped (within a sample)
    assert sum(len(c.audio.data) for c in chunks) // 2 < 0.9 * out.result.duration_s * rate
    stamps = np.array([_t(m.header.stamp) for m in g.states])
    pos = np.array([m.position for m in g.states])
    assert np.abs(np.diff(pos[stamps > t_cancel - 0.1], axis=0)).max() < 0.15   # a blend
    # the player's velocity limit may stretch the blend beyond its 0.3 s: judge the rest by
    # the last 0.1 s of the stream, which runs at least 1 s past the end of the speech
    rested = stamps >= stamps[-1] - 0.1
    assert stamps[-1] > t_cancel + 1.0 and rested.any()
    assert np.abs(pos[rested] - idle).max() < 1e-9, np.abs(pos - idle).max(axis=1)[
        stamps > t_cancel]                                                     # at rest


def test_topics_audio_goals_and_bad_goals(tmp_path):
    import soundfile
    from conftest import espeak
    params, _ = yaml_parameters('speech_gestures')     # the shipped parameter file works
    params['urdf'] = str(URDF)
    with ros_context() as ctx:
        g = Graph(ctx, **params)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            from std_msgs.msg import Empty, String
            g.text_pub.publish(String(data='Hello there.'))
            assert spin.wait_for(lambda: len(g.trajectories) == 1 and g.audio, 30.0)
            assert _key(g.trajectories[0].header.stamp) == _key(g.audio[0].header.stamp)
            g.cancel_pub.publish(Empty())
            assert spin.wait_for(lambda: len(g.trajectories) == 2, 10.0)
            _, bad = g.send(spin)                                  # neither text nor audio
            assert spin.wait_for(bad.done, 10.0)
            wav = espeak(tmp_path / 'other.wav', 'From another engine.')
            y, sr = soundfile.read(wav, dtype='int16')
            _, res = g.send(spin, audio=y.astype('<i2').tobytes(), sample_rate=int(sr),
                            channels=1, sample_format='S16LE')
            assert spin.wait_for(res.done, 30.0)
            # interrupt: a new goal cuts the playing one and blends from where the arms are
            _, long = g.send(spin, 'This sentence is interrupted before it is over, by another.')
            assert spin.wait_for(lambda: any(f.feedback.progress > 0.3 for f in g.feedback
                                             if f.feedback.state == 'playing'), 30.0)
            n = len(g.trajectories)
            _, new = g.send(spin, 'Sorry, one moment.', interrupt=True)
            assert spin.wait_for(lambda: long.done() and new.done(), 30.0)
            spin.wait_for(lambda: g.samples(new.result().result) >= round(
                new.result().result.duration_s * g.say.rate), 5.0)
    assert not bad.result().result.done and 'neither text nor audio' in \
        bad.result().result.message
    out = res.result().result
    assert out.done and out.duration_s == pytest.approx(len(y) / sr)
    cut, took_over = long.result().result, new.result().result
    assert cut.cancelled and 'interrupted' in cut.message and took_over.done
    assert _t(took_over.start) < _t(cut.start) + cut.duration_s     # it did not wait
    blend = [m for m in g.trajectories[n:] if _key(m.header.stamp) == _key(took_over.start)]
    assert np.abs(np.array(blend[0].points[0].positions) - g.say.queue.rest).max() > 1e-3
    # (from the current pose, not from rest)
    # from the new start on only the new utterance sounds: the cut one's audio stopped
    assert g.samples(took_over) == round(took_over.duration_s * g.say.rate)


def test_the_rules_are_switched_by_parameters():
    _interfaces()                              # the Say action is built (else: skip/fail)
    with ros_context() as ctx:
        from gesture_synth.nodes.say_node import SpeechGestures
        node = SpeechGestures(context=ctx, parameter_overrides=[
            Parameter('urdf', value=str(URDF)), Parameter('paper', value=True),
            Parameter('align_beats', value=True)])
        try:
            s = node.planner.synth
            assert (s.rest_in_pauses, s.align_beats, s.split_phrases,
                    s.model.hsmm.emission_weight) == (False, True, False, 1.0)
            assert node.planner.context.context_s == 0.0       # each utterance on its own
        finally:
            node.destroy_node()
