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

"""The live graph end to end with the real rclpy, at real-time pace.

audio_source (a WAV) -> prosody_node -> decoder_node -> player_node -> joint_states: every
value within the URDF limits, a steady rate, gestures that move, motion that starts about
lag_s after the speech, and trajectories that arrive before they are due.
"""

import os
import pathlib
import signal
import subprocess
import sys

import numpy as np
import pytest
import soundfile

from gesture_synth.kinematics import joint_limits
from rosutil import DOMAIN_ID, require_audio_msgs, ros_context, Spinner  # skips without rclpy

from sensor_msgs.msg import JointState  # noqa: E402, I100
from std_msgs.msg import Int32MultiArray  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
#: Topics of this run under their own namespace: concurrent runs may share a domain.
NS = f'/test_{os.getpid()}'
URDF = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'
LAG_S, RATE_HZ, BLEND_S = 1.0, 50.0, 0.4
#: Silence in front of the speech [s]: covers DDS discovery of a new audio_source process.
LEAD_S = 3.0
#: Speech that may be lost to DDS discovery beyond the leading silence [s].
DISCOVERY_LOSS_S = 1.0


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _spawn(module: str, params: dict, log: pathlib.Path) -> subprocess.Popen:
    """Start one node as its own process (its ``main``), on this run's ROS domain."""
    args = [sys.executable, '-m', f'gesture_synth.nodes.{module}', '--ros-args', '-r',
            f'__ns:={NS}']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    with open(log, 'w') as out:
        return subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT)


def _stop(procs) -> list:
    """Interrupt the node processes (Ctrl-C); return their exit codes."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=10.0))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append('killed')
    return codes


def _heard(chunks) -> list:
    """Return the label chunks of the first stream that ended with 2 s of frames, or [].

    Chunks of a new source that arrive before its audio_info are decoded with the previous
    format; when the info comes, prosody_node restarts the stream: that short stream is
    skipped here.
    """
    stream = []
    for c in chunks:
        if stream and c.start_s != stream[0].start_s:
            stream = []
        stream.append(c)
        if c.end and c.first >= 80:
            return stream
        if c.end:
            stream = []
    return []


class Graph:
    """The live graph: every node in a process of its own (its ``main``), a probe here.

    prosody_node, decoder_node and player_node stay up for the module; audio_source is
    started for each WAV.
    """

    def __init__(self, logs: pathlib.Path):
        import rclpy
        from gesture_synth.nodes.messages import msg_to_labels
        from gesture_synth.nodes.prosody_node import PROSODY_QOS
        from gesture_synth.nodes.ros_bridge import JOINT_STATE_QOS, TRAJECTORY_QOS
        self.logs = logs
        self.procs = [_spawn('prosody_node', {'lag_s': LAG_S}, logs / 'prosody.log'),
                      _spawn('decoder_node', {'lag_s': LAG_S}, logs / 'decoder.log'),
                      _spawn('player_node', {'urdf': URDF, 'publish_rate_hz': RATE_HZ,
                                             'blend_s': BLEND_S}, logs / 'player.log')]
        self.seen = {'states': [], 'labels': [], 'trajs': []}
        self.source_codes = []
        self._ctx = ros_context()
        self.ctx = self._ctx.__enter__()
        probe = rclpy.create_node('test_probe', context=self.ctx, namespace=NS)
        self.probe, clock, seen = probe, probe.get_clock(), self.seen
        probe.create_subscription(JointState, 'joint_states',
                                  lambda m: seen['states'].append(m), JOINT_STATE_QOS)
        probe.create_subscription(Int32MultiArray, 'prosody_labels',
                                  lambda m: seen['labels'].append(msg_to_labels(m)),
                                  PROSODY_QOS)
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', lambda m: seen[
            'trajs'].append((m, clock.now().nanoseconds * 1e-9)), TRAJECTORY_QOS)
        self.spin = Spinner(self.ctx, probe).__enter__()

    def play(self, wav: pathlib.Path) -> dict:
        """Play wav through the graph; return what the probe saw meanwhile."""
        probe, seen = self.probe, self.seen
        assert self.spin.wait_for(lambda: len(seen['states']) >= 5 and probe.count_subscribers(
            'audio') >= 1 and probe.count_subscribers('prosody_labels') >= 2
            and probe.count_publishers('gesture_trajectory') >= 1, timeout_s=60.0)
        for v in seen.values():
            v.clear()
        # audio_source is a process too; what it sends before DDS has matched it with
        # prosody_node is lost, so the speech follows LEAD_S of silence and the stream
        # starts at the first chunk that arrives
        y, sr = soundfile.read(wav, dtype='int16')
        padded = self.logs / f'padded_{wav.stem}.wav'            # run-time copy
        soundfile.write(padded, np.concatenate([np.zeros(int(LEAD_S * sr), y.dtype), y]), sr,
                        subtype='PCM_16')
        source = _spawn('audio_source', {'file': padded}, self.logs / f'source_{wav.stem}.log')
        try:
            assert self.spin.wait_for(lambda: _heard(seen['labels']),
                                      timeout_s=LEAD_S + len(y) / sr + 30.0)
        finally:
            self.source_codes += _stop([source])
        labels = _heard(seen['labels'])
        start = labels[0].start_s
        duration = labels[-1].first * 0.025            # of the stream heard
        end = start + duration + LAG_S + BLEND_S + 0.3
        assert self.spin.wait_for(lambda: _stamp(seen['states'][-1]) > end, timeout_s=10.0)
        out = {k: list(v) for k, v in seen.items()}
        out.update(labels=labels, speech_s=len(y) / sr, start=start, duration=duration,
                   logs={p.stem: p.read_text() for p in self.logs.glob('*.log')})
        return out

    def close(self) -> list:
        """Stop everything; return the exit codes of the node processes."""
        try:
            self.spin.__exit__(None, None, None)
            self._ctx.__exit__(None, None, None)
        finally:
            codes = _stop(self.procs)
        return codes


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    """Start the graph once for the module; its processes must stop cleanly on Ctrl-C."""
    require_audio_msgs()
    g = Graph(tmp_path_factory.mktemp('logs'))
    yield g
    codes = g.close()
    assert codes + g.source_codes == [0] * (3 + len(g.source_codes)), {
        p.stem: p.read_text() for p in g.logs.glob('*.log')}


def _check(seen: dict) -> None:
    limits = joint_limits(URDF)
    states = [m for m in seen['states'] if _stamp(m) >= seen['start']]
    names = list(states[0].name)
    pos = np.array([m.position for m in states])
    stamps = np.array([_stamp(m) for m in states]) - seen['start']
    lo = np.array([limits[n][0] for n in names])
    hi = np.array([limits[n][1] for n in names])
    assert np.all(pos >= lo - 1e-9) and np.all(pos <= hi + 1e-9)
    # a steady rate: median period and (nearly) every tick there
    periods = np.diff(stamps)
    assert np.median(periods) == pytest.approx(1.0 / RATE_HZ, rel=0.2)
    assert len(states) >= 0.8 * stamps[-1] * RATE_HZ
    # the speech was heard (nearly) whole and decoded (a stalled source makes a gap, filled);
    # DDS discovery of a new publisher process can drop its first chunks on a loaded machine,
    # which the leading silence mostly covers: allow up to DISCOVERY_LOSS_S more
    n = sum(len(c.labels) for c in seen['labels'])
    assert seen['labels'][-1].first == n, seen['logs']
    assert ((seen['speech_s'] - DISCOVERY_LOSS_S) / 0.025 - 3 <= n
            <= (seen['speech_s'] + LEAD_S) / 0.025 + 3), n
    assert 'Traceback' not in ''.join(seen['logs'].values()), seen['logs']
    # the arms move during the speech (delayed by the lag), not only rest
    moving = np.any(np.abs(pos) > 1e-3, axis=1)
    first = stamps[np.argmax(moving)]
    due = np.array([_stamp(m) - t for m, t in seen['trajs']])
    print(f'first motion {first:.3f} s; slack of the trajectories [s]: '
          f'{np.round(np.sort(due)[:5], 3)}; periods: median {np.median(periods):.4f}, max '
          f'{periods.max():.3f}; frames {n}')
    assert LAG_S - BLEND_S - 0.05 <= first <= LAG_S + 1.0
    # (the last lag_s of speech commits when the stream ends, new_stream_gap_s after the
    # audio stops: its motion comes late and is partly skipped, so it is not checked)
    speech = (stamps > LAG_S) & (stamps < seen['duration'])
    assert np.mean(moving[speech]) > 0.8
    assert np.max(np.ptp(pos[speech], axis=0)) > 0.2                 # radians of motion
    assert len(np.unique(np.round(pos[speech], 4), axis=0)) > 0.5 * speech.sum()
    # trajectories come before they are due (the lag covers the decoding); on this shared
    # 2-core machine a loaded moment makes some a little late, hence the tolerance
    assert len(due) > 5 and np.mean(due > -0.3) >= 0.8, os.getloadavg()


def test_zeggs_take_through_the_graph(graph, zeggs, tmp_path):
    y, sr = soundfile.read(zeggs['wav'], dtype='int16')
    clip = tmp_path / 'zeggs_10s.wav'                     # run-time copy, never committed
    soundfile.write(clip, y[:10 * sr], sr, subtype='PCM_16')
    _check(graph.play(clip))


def test_espeak_sentence_through_the_graph(graph, sentence_wav):
    assert soundfile.info(sentence_wav).samplerate != 16000    # resampled on the way
    _check(graph.play(sentence_wav))
