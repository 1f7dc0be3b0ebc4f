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

"""The chain is ready before the speech: every node started at once, no leading silence.

audio_source, prosody_node, decoder_node and player_node start together as processes (as a
launch file starts them); audio_source waits for the chain (``wait_for_subscribers``), so
the speech is heard from its first sample and the motion of its first 0.5 s is planned and
sent. Without the wait, the speech played while the other nodes were still starting
(several seconds here) and its start got no motion. Correctness only: no clock is asserted.
It failed in 2 of 3 fresh runs once: prosody_node imported scipy.signal on its first chunk
(22.05 kHz audio needs resampling), which held it for 1.5 s idle and 4-5 s beside the other
nodes' cold numba compiles, and its queue of 2 s of chunks overflowed (1.7-2.6 s of the
speech lost: a gap filled with silence, or a new stream); now the resampling is loaded
before it subscribes, and its queue holds 20 s. And warm, 3 runs in 4 lacked 9-11 frames:
the gate opened before prosody_node had subscribed audio_info, its first chunks were read
as 16 kHz and the format's arrival restarted the stream; now it subscribes audio last and
holds the first chunks while an offered audio_info has not come.
"""

import os

import numpy as np
import pytest
import soundfile

from rosutil import (require_audio_msgs, ros_context, spawn_node, Spinner,  # skips w/o rclpy
                     stop_nodes)

from std_msgs.msg import Int32MultiArray  # noqa: E402, I100
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NS = f'/test_ready_{os.getpid()}'
#: A lag and idle ends long enough that a loaded host's stalls do not split the stream
#: (what is checked is where the speech starts, not the timing).
LAG_S, END_IDLE_S = 3.0, 2.5
#: The speech whose motion must be sent [s] (issue 21).
FIRST_S = 0.5


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_the_first_half_second_of_speech_gets_motion(tmp_path, sentence_wav):
    msgs = require_audio_msgs()
    import rclpy
    from gesture_synth.nodes.messages import msg_to_labels
    from gesture_synth.nodes.bridge.conversions import msg_to_trajectory
    from gesture_synth.nodes.bridge.qos import AUDIO_QOS, PROSODY_QOS, TRAJECTORY_QOS
    y, sr = soundfile.read(sentence_wav, dtype='int16')
    with ros_context() as ctx:
        probe = rclpy.create_node('test_probe', context=ctx, namespace=NS)
        clock = probe.get_clock()
        seen = {'audio': [], 'labels': [], 'trajs': []}
        probe.create_subscription(msgs.AudioDataStamped, 'audio', lambda m: seen[
            'audio'].append((_stamp(m), len(m.audio.data) // 2)), AUDIO_QOS)
        probe.create_subscription(Int32MultiArray, 'prosody_labels', lambda m: seen[
            'labels'].append(msg_to_labels(m)), PROSODY_QOS)
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', lambda m: seen[
            'trajs'].append((msg_to_trajectory(m), clock.now().nanoseconds)), TRAJECTORY_QOS)
        # the probe is one more subscriber of each topic than the chain's own
        wanted = '[audio>=2, prosody_labels>=2, gesture_trajectory>=2]'
        # the gate's fallback (wait_timeout_s) past the liveness bound: a cold numba cache on
        # a loaded host took more than its default 60 s to start the chain
        procs = [spawn_node('audio_source', {'file': sentence_wav,
                                             'wait_for_subscribers': wanted,
                                             'wait_timeout_s': 600.0},
                            tmp_path / 'source.log', NS),
                 spawn_node('prosody_node', {'lag_s': LAG_S, 'end_idle_s': END_IDLE_S},
                            tmp_path / 'prosody.log', NS),
                 spawn_node('decoder_node', {'lag_s': LAG_S, 'end_idle_s': END_IDLE_S},
                            tmp_path / 'decoder.log', NS),
                 spawn_node('player_node', {}, tmp_path / 'player.log', NS)]
        try:
            with Spinner(ctx, probe) as spin:
                # a liveness bound: every chunk, then the end of the stream after it
                assert spin.wait_for(lambda: sum(k for _, k in seen['audio']) >= len(y) and
                                     seen['labels'] and seen['labels'][-1].end,
                                     timeout_s=600.0), _logs(tmp_path)
                spin.wait_for(lambda: False, timeout_s=1.0)      # the last trajectory
        finally:
            codes = stop_nodes(procs)
    logs = _logs(tmp_path)
    assert codes == [0, 0, 0, 0], logs
    assert 'chain ready' in logs['source'] and 'without the chain' not in logs['source']
    # the speech was heard from its first sample: every chunk, the stream from frame 0 at
    # the first chunk's stamp, labels for all of it
    # (the probe is not the chain: its own first label message may be lost to a slow match)
    labels = seen['labels']
    assert sum(k for _, k in seen['audio']) == len(y), logs
    start = labels[0].start_s
    assert start == pytest.approx(seen['audio'][0][0], abs=1e-6)
    assert labels[-1].end and labels[-1].first >= len(y) / sr / 0.025 - 3
    # the motion of its first FIRST_S was sent, and it moves
    rows = [traj.positions[(stamp + traj.times >= start + LAG_S)
                           & (stamp + traj.times <= start + LAG_S + FIRST_S)]
            for traj, stamp in (t for t, _ in seen['trajs'])]
    first = np.concatenate([r for r in rows if len(r)])
    assert len(first) >= FIRST_S / 0.025 - 2
    assert np.max(np.ptp(first, axis=0)) > 0.05                   # radians of motion


def _logs(folder) -> dict:
    return {p.stem: p.read_text() for p in folder.glob('*.log')}
