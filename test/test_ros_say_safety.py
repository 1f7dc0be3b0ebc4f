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

"""speech_gestures on a robot's network (issue 24): any goal from anyone is only spoken.

The reproducers of the issue through the say action, with the real rclpy and real engines
(espeak-ng, a hung shell script): text read as options, path voices, the hung engine's
child, 3 Hz and 4294967295 Hz PCM. Each comes back refused in one line or spoken literally,
nothing is left running, and cancels are answered while an engine hangs.
"""

import shutil
import signal
import subprocess

import numpy as np
import pytest

from processes import alive, all_dead, hung_engine, logged_pids
from test_ros_say import _interfaces, _probe_class, _ready, Graph, MultiSpinner
from rosutil import ros_context, spawn_node, Spinner, stop_nodes  # noqa: I100 (skips w/o rclpy)

pytestmark = [pytest.mark.ros, pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                                  reason='espeak-ng is not installed')]


def _tone(rate: int, seconds: float = 1.0) -> bytes:
    """Return S16LE PCM of a syllable-like tone (speech enough for the planner)."""
    t = np.arange(int(rate * seconds)) / rate
    y = 0.3 * np.sin(2 * np.pi * 140 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 4 * t)) ** 2
    return (y * 32767).astype('<i2').tobytes()


def _result(spin, g, **fields):
    """Send a goal, wait for its end; return (status, result)."""
    _, res = g.send(spin, **fields)
    assert spin.wait_for(res.done, 60.0)
    return res.result().status, res.result().result


BAD_GOALS = [
    (dict(audio=bytes(40_000), sample_rate=3, channels=1, sample_format='S16LE'),
     'sample_rate=3 Hz is outside the 4000-384000 Hz'),
    (dict(audio=bytes(40_000), sample_rate=7), 'sample_rate=7 Hz'),
    (dict(audio=bytes(40_000), sample_rate=4294967295), 'sample_rate=4294967295 Hz'),
    (dict(audio=bytes(40_000), sample_rate=0), 'sample_rate=0 Hz'),
    (dict(audio=bytes(40_000), sample_rate=16000, channels=9), 'channels=9'),
    (dict(audio=bytes(40_000), sample_rate=16000, sample_format='MP3'), "format 'MP3'"),
    (dict(audio=bytes(40_001), sample_rate=16000), 'not a whole number'),
    (dict(audio=bytes(2 * 4000 * 61), sample_rate=4000), 'lasts 61.0 s; at most 60 s'),
    (dict(text='Hello.', voice='../../../../tmp/x/evil'), 'is not a voice name'),
    (dict(text='Hello.', voice='-f/etc/hostname'), 'is not a voice name'),
    (dict(text='x' * 100_000), 'at most 5000'),
    (dict(), 'neither text nor audio'),
]


def test_bad_goals_are_refused_in_one_line_and_the_node_still_speaks():
    from action_msgs.msg import GoalStatus
    with ros_context() as ctx:
        g = Graph(ctx)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            outcomes = [_result(spin, g, **fields) for fields, _ in BAD_GOALS]
            status, ok = _result(spin, g, text='Hello.')
            from rclpy.parameter import Parameter
            refused = g.say.set_parameters([Parameter('voice', value='../../../../tmp/x')])[0]
    for (status_bad, result), (fields, message) in zip(outcomes, BAD_GOALS):
        assert status_bad == GoalStatus.STATUS_ABORTED and not result.done, fields
        assert message in result.message and len(result.message.splitlines()) == 1, \
            (fields.keys(), result.message)
    assert status == GoalStatus.STATUS_SUCCEEDED and ok.done
    assert not refused.successful and 'not a voice name' in refused.reason


def test_a_text_like_an_option_is_spoken_literally_by_a_command_engine(tmp_path):
    literal = tmp_path / 'literal.wav'
    subprocess.run(['espeak-ng', '-w', str(literal), '--', '-f/etc/hostname'], check=True)
    import soundfile
    info = soundfile.info(literal)
    with ros_context() as ctx:
        g = Graph(ctx, tts='command:espeak-ng -w {wav} {text}', sample_rate=info.samplerate)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            _, said = _result(spin, g, text='-f/etc/hostname')
            spin.wait_for(lambda: g.samples(said) >= info.frames, 10.0)
    assert said.done, said.message
    assert said.duration_s == pytest.approx(info.frames / info.samplerate)   # 2.18 s, not 0.73
    assert g.samples(said) == info.frames


def test_cancels_are_answered_while_the_engine_hangs_and_nothing_is_left(tmp_path):
    from action_msgs.msg import GoalStatus
    from std_msgs.msg import Empty
    script, log = hung_engine(tmp_path)
    with ros_context() as ctx:
        g = Graph(ctx, tts=f'command:{script} {{wav}}', tts_timeout_s=600.0)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            first, res_first = g.send(spin, text='Hello.')             # hangs in the engine
            assert spin.wait_for(lambda: len(logged_pids(log)) == 2, 30.0)
            bad_status, bad = _result(spin, g, audio=bytes(40_000), sample_rate=3)
            engine_still_hung = all(alive(p) for p in logged_pids(log))   # answered meanwhile
            second, res_second = g.send(spin, text='Nice to meet you.')  # waits behind it
            second.cancel_goal_async()                                 # answered at once
            assert spin.wait_for(res_second.done, 30.0)
            first.cancel_goal_async()
            assert spin.wait_for(res_first.done, 30.0)
            dead_after_cancel = all_dead(logged_pids(log))
            _, res_third = g.send(spin, text='Are you there?')         # hangs, then say_cancel
            assert spin.wait_for(lambda: len(logged_pids(log)) == 4, 30.0)
            g.cancel_pub.publish(Empty())
            assert spin.wait_for(res_third.done, 30.0)
            _, said = _result(spin, g, audio=_tone(16000), sample_rate=16000)  # still plays
    for res in (res_first, res_second):
        assert res.result().status == GoalStatus.STATUS_CANCELED
        assert res.result().result.cancelled
        assert 'cancelled before it started' in res.result().result.message
    assert bad_status == GoalStatus.STATUS_ABORTED and 'sample_rate=3 Hz' in bad.message
    assert engine_still_hung
    assert res_third.result().status == GoalStatus.STATUS_ABORTED
    assert res_third.result().result.cancelled
    assert dead_after_cancel and len(logged_pids(log)) == 4 and all_dead(logged_pids(log))
    assert said.done, said.message


def test_a_hung_engine_times_out_with_a_line_and_leaves_nothing(tmp_path):
    from action_msgs.msg import GoalStatus
    script, log = hung_engine(tmp_path)
    with ros_context() as ctx:
        g = Graph(ctx, tts=f'command:{script} {{wav}}', tts_timeout_s=1.0)
        with MultiSpinner(ctx, *g.nodes) as spin:
            _ready(spin, g)
            status, result = _result(spin, g, text='Hello.')
    assert status == GoalStatus.STATUS_ABORTED
    assert 'no answer within 1 s' in result.message and len(result.message.splitlines()) == 1
    assert len(logged_pids(log)) == 2 and all_dead(logged_pids(log))


def test_a_bad_template_or_voice_stops_the_node_at_start_in_one_line():
    from gesture_synth.errors import ParameterError
    from gesture_synth.nodes.say_node import SpeechGestures
    from rclpy.parameter import Parameter
    for name, value, match in [('tts', 'command:espeak-ng -w {wav} {text.__class__}',
                                r'field \{text.__class__\}'),
                               ('voice', '../../../../tmp/x/evil', 'not a voice name')]:
        with ros_context() as ctx, pytest.raises(ParameterError, match=match):
            SpeechGestures(context=ctx, parameter_overrides=[Parameter(name, value=value)])


def test_stopping_the_node_stops_a_hung_engine_it_runs(tmp_path):
    # the engine runs in a session of its own, which neither Ctrl-C nor the node's os._exit
    # reaches: the node kills the groups it started before it exits
    from rclpy.action import ActionClient
    Say = _interfaces().Say
    script, log = hung_engine(tmp_path)
    ns = f'/say_stop_{tmp_path.name}'
    node_log = tmp_path / 'say_node.log'
    proc = spawn_node('say_node', {'tts': f'command:{script} {{wav}}'}, node_log, ns)
    try:
        with ros_context() as ctx:
            probe = _probe_class()('say_stop_probe', context=ctx, namespace=ns)
            client = probe.own(ActionClient(probe, Say, 'say'))
            with Spinner(ctx, probe) as spin:
                assert spin.wait_for(client.server_is_ready, 120.0), node_log.read_text()
                client.send_goal_async(Say.Goal(text='Hello.'))
                assert spin.wait_for(lambda: len(logged_pids(log)) == 2, 60.0)
                codes = stop_nodes([proc], signal.SIGINT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert codes == [0], node_log.read_text()
    assert all_dead(logged_pids(log)), node_log.read_text()


def test_the_say_server_is_whole_before_its_node_can_run_it():
    """A goal taken the moment the server joins its node finds everything its handler needs.

    rclpy's own ActionServer joins the node one statement before it sets the logger that a
    goal request's handler writes to (the control): a goal in that window killed the say
    node's executor in CI. The node's server (:mod:`gesture_synth.nodes.bridge.action_server`)
    has it already.
    """
    from rclpy.action import ActionServer
    from gesture_synth.nodes.bridge.action_server import WholeActionServer
    Say = _interfaces().Say
    seen, servers = [], []
    with ros_context() as ctx:
        node = _probe_class()('whole_server_probe', context=ctx)
        add = node.add_waitable

        def add_and_look(waitable):
            seen.append(hasattr(waitable, '_logger'))
            add(waitable)

        node.add_waitable = add_and_look
        try:
            for cls in (ActionServer, WholeActionServer):
                servers.append(cls(node, Say, f'say_{cls.__name__}',
                                   execute_callback=lambda handle: Say.Result()))
        finally:
            for server in servers:
                server.destroy()
            node.destroy_node()
    assert seen == [False, True], ('rclpy now sets its logger before the server joins its '
                                   'node: WholeActionServer can go' if seen[0] else seen)
