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
value within the URDF position and velocity limits, stamps that increase, the speech heard
whole and in order, trajectories in order that cover it, and arms that move. Correctness
only: how late the motion starts, the tick rate and the trajectories' slack are timing, and
are printed by benchmarks/bench_ros_chain.py instead (a loaded machine must not fail this).
"""

import os
import pathlib

import numpy as np
import pytest
import soundfile

from gesture_synth.robot.kinematics import joint_limits
from rosutil import (require_audio_msgs, ros_context, spawn_node, Spinner,  # skips w/o rclpy
                     stop_nodes)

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


def _heard(chunks) -> list:
    """Return the label chunks of the first stream that ended with 2 s of frames, or [].

    Chunks of a new source that arrive before its audio_info are decoded with the previous
    format; when the info comes (audio_source repeats it every 0.5 s), prosody_node restarts
    the stream: that short stream is skipped here.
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
        from gesture_synth.nodes.bridge.qos import (AUDIO_QOS, JOINT_STATE_QOS, PROSODY_QOS,
                                                    TRAJECTORY_QOS)
        from audio_common_msgs.msg import AudioDataStamped
        self.logs = logs
        # end_idle_s near lag_s: a loaded host's stalls must not split the stream in two
        self.procs = [spawn_node('prosody_node', {'lag_s': LAG_S, 'end_idle_s': 0.8},
                                 logs / 'prosody.log', NS),
                      spawn_node('decoder_node', {'lag_s': LAG_S, 'end_idle_s': 0.9},
                                 logs / 'decoder.log', NS),
                      spawn_node('player_node', {'urdf': URDF, 'publish_rate_hz': RATE_HZ,
                                                 'blend_s': BLEND_S}, logs / 'player.log', NS)]
        self.seen = {'states': [], 'labels': [], 'trajs': [], 'audio': []}
        # audio that prosody_node skipped to catch up (a loaded host), as it reports it
        self.skips = {'skipped_s': 0.0, 'reports': 0}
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
        probe.create_subscription(AudioDataStamped, 'audio', lambda m: seen['audio'].append(
            (_stamp(m), len(m.audio.data) // 2)), AUDIO_QOS)     # (stamp, mono S16 samples)
        from diagnostic_msgs.msg import DiagnosticArray
        probe.create_subscription(DiagnosticArray, 'diagnostics', self._on_diagnostics,
                                  TRAJECTORY_QOS)
        self.spin = Spinner(self.ctx, probe).__enter__()

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            if st.name.endswith('audio input'):
                values = {kv.key: kv.value for kv in st.values}
                self.skips.update(skipped_s=float(values['skipped_s']),
                                  reports=self.skips['reports'] + 1)

    def play(self, wav: pathlib.Path) -> dict:
        """Play wav through the graph; return what the probe saw meanwhile."""
        probe, seen = self.probe, self.seen
        # the probe records prosody_node's labels from their first frame: it must know that
        # publisher before the stream starts (its labels are volatile; the nodes, compiled
        # ahead of time, can be up before DDS has matched it with the probe)
        assert self.spin.wait_for(lambda: len(seen['states']) >= 5 and probe.count_subscribers(
            'audio') >= 1 and probe.count_subscribers('prosody_labels') >= 2
            and probe.count_publishers('prosody_labels') >= 1
            and probe.count_publishers('gesture_trajectory') >= 1, timeout_s=60.0)
        for v in seen.values():
            v.clear()
        skipped0 = self.skips['skipped_s']
        # audio_source is a process too; what it sends before DDS has matched it with
        # prosody_node is lost, so the speech follows LEAD_S of silence and the stream
        # starts at the first chunk that arrives
        y, sr = soundfile.read(wav, dtype='int16')
        padded = self.logs / f'padded_{wav.stem}.wav'            # run-time copy
        soundfile.write(padded, np.concatenate([np.zeros(int(LEAD_S * sr), y.dtype), y]), sr,
                        subtype='PCM_16')
        source = spawn_node('audio_source', {'file': padded},
                            self.logs / f'source_{wav.stem}.log', NS)
        try:
            assert self.spin.wait_for(lambda: _heard(seen['labels']),
                                      timeout_s=LEAD_S + len(y) / sr + 30.0)
        finally:
            self.source_codes += stop_nodes([source])
        labels = _heard(seen['labels'])
        start = labels[0].start_s
        duration = labels[-1].first * 0.025            # of the stream heard
        end = start + duration + LAG_S + BLEND_S + 0.3
        assert self.spin.wait_for(lambda: _stamp(seen['states'][-1]) > end, timeout_s=10.0)
        reports = self.skips['reports']                 # a report after the stream's end
        self.spin.wait_for(lambda: self.skips['reports'] > reports + 1, timeout_s=10.0)
        out = {k: list(v) for k, v in seen.items()}
        audio_end = max(stamp + n / sr for stamp, n in seen['audio'])
        out.update(labels=labels, speech_s=len(y) / sr, start=start, duration=duration,
                   skipped_s=self.skips['skipped_s'] - skipped0, all_labels=out['labels'],
                   audio_s=audio_end - start,
                   logs={p.stem: p.read_text() for p in self.logs.glob('*.log')})
        return out

    def close(self) -> list:
        """Stop everything; return the exit codes of the node processes."""
        try:
            self.spin.__exit__(None, None, None)
            self._ctx.__exit__(None, None, None)
        finally:
            codes = stop_nodes(self.procs)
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
    lo, hi, vmax = (np.array([limits[n][i] for n in names]) for i in range(3))
    assert np.all(pos >= lo - 1e-9) and np.all(pos <= hi + 1e-9)
    _check_steps(states, pos, vmax)
    _check_labels(seen)
    assert 'Traceback' not in ''.join(seen['logs'].values()), seen['logs']
    _check_trajectories(seen)
    # the arms move during the speech, not only rest (when they start is timing)
    assert np.max(np.ptp(pos, axis=0)) > 0.2                      # radians of motion


def _check_steps(states, pos, vmax) -> None:
    """Check that stamps strictly increase and no tick steps over the URDF velocity limit.

    Between two received ticks the allowance is vmax x their stamp gap: the probe of a
    loaded host misses ticks, and across k missed ticks the player may move k allowed steps.
    That a late tick does not catch up (one tick's step at most) is test_playback's, on a
    simulated clock where every tick is seen.
    """
    ns = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in states])
    assert np.all(np.diff(ns) > 0)
    dt = (np.diff(ns) * 1e-9)[:, None]
    over = np.abs(np.diff(pos, axis=0)) > vmax * (dt + 2e-9) + 1e-12
    assert not over.any(), f'{over.any(axis=1).sum()} of {len(states)} ticks too fast'


def _check_labels(seen: dict) -> None:
    """Check that the speech was heard whole and in order: no frames lost between chunks.

    DDS discovery of a new publisher process can drop its first chunks, which the leading
    silence mostly covers: up to DISCOVERY_LOSS_S more may be missing, and what prosody_node
    skipped to catch up on a loaded host, as it reported on diagnostics (nothing else may be
    missing: nothing is dropped silently). No frames are made up
    either: the stream spans at most the audio clock from its start to the last chunk's end.
    That can exceed LEAD_S + the speech: audio_source restamps at the wall clock after a
    stall, and prosody_node fills the gap in the stamps with silence.
    """
    body = [c for c in seen['labels'] if not c.end]
    firsts = np.array([c.first for c in body])
    assert np.array_equal(firsts, np.cumsum([0] + [len(c.labels) for c in body])[:-1])
    n = sum(len(c.labels) for c in seen['labels'])
    assert seen['labels'][-1].first == n, seen['logs']
    lost = DISCOVERY_LOSS_S + seen['skipped_s']
    # (a catch-up ends the stream and starts another: then every stream's frames count)
    heard = sum(len(c.labels) for c in seen['all_labels']) if seen['skipped_s'] else n
    assert (seen['speech_s'] - lost) / 0.025 - 3 <= heard and n <= seen['audio_s'] / 0.025 + 3, (
        n, heard, seen['audio_s'], seen['skipped_s'])


def _check_trajectories(seen: dict) -> None:
    """Check that the stream's trajectories come in order and cover the speech.

    (Up to the last 2 lag_s: the end of the stream commits its tail, rest included.)
    """
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    ours = [msg_to_trajectory(m) for m, _ in seen['trajs']]
    ours = [(traj, stamp) for traj, stamp in ours if stamp >= seen['start']]
    stamps = [stamp for _, stamp in ours]
    assert len(ours) > 5 and stamps == sorted(stamps)
    ends = max(stamp + traj.times[-1] for traj, stamp in ours)
    want = seen['start'] + seen['duration'] - 2 * LAG_S
    assert ends >= want, (ends - seen['start'], seen['duration'])


def test_zeggs_take_through_the_graph(graph, zeggs, tmp_path):
    y, sr = soundfile.read(zeggs['wav'], dtype='int16')
    clip = tmp_path / 'zeggs_10s.wav'                     # run-time copy, never committed
    soundfile.write(clip, y[:10 * sr], sr, subtype='PCM_16')
    _check(graph.play(clip))


def test_espeak_sentence_through_the_graph(graph, sentence_wav):
    assert soundfile.info(sentence_wav).samplerate != 16000    # resampled on the way
    _check(graph.play(sentence_wav))


def test_the_tail_is_played_when_the_audio_simply_stops(graph, sentence_wav):
    """The audio stops with no end marker: the stream ends after end_idle_s, and its tail.

    prosody_node ends the stream after end_idle_s without audio and the decoder commits
    the rest, so the trajectories reach the end of the speech (within one 25 ms frame)
    instead of stopping up to 2 lag_s short, and the player joins it within the limits.
    """
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    seen = graph.play(sentence_wav)
    _check(seen)
    ours = [msg_to_trajectory(m) for m, _ in seen['trajs']]
    ends = max(stamp + traj.times[-1] for traj, stamp in ours if stamp >= seen['start'])
    assert ends >= seen['start'] + seen['duration'] - 0.025, (
        ends - seen['start'], seen['duration'])
