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

"""Benchmark: sync between the audio and the motion of the say action (target <= 20 ms).

speech_gestures and player_node run as processes of their own (real rclpy, real DDS); this
process sends queued ``say`` goals (espeak-ng texts) and records ``audio``,
``gesture_trajectory`` and ``joint_states``. Per utterance:

- *stamp error*: first audio chunk stamp - JointTrajectory header stamp (the shared start);
- *motion - plan*: how far the joint_states stream trails its gesture_trajectory: the
  least-squares shift laying the plan onto the stamped poses over its first 0.5 s of
  motion (motion_offset.py, bench_audio_sync's measure too), and *motion - audio*: that
  shift plus the plan's stamp - the audio start stamp (the target is on it);
- *first moving tick*: stamp of the first joint_states tick that moves - the audio start
  stamp (the measure before: 0-20 ms at 50 Hz wherever the motion is, as it says where the
  ticks fall; the joint_states before it are at rest);
- *audio late*: wall time the first audio chunk arrived here - its stamp (what an audio
  player that plays on arrival adds), and *motion early*: the start stamp - wall time the
  trajectory arrived (> 0: the player had it in time);
- *gap*: start - end of the previous utterance (queueing: >= gap_s).

Usage: ``python benchmarks/bench_say.py [--quick]`` (needs the rclpy wheels and the
interfaces of ROS_ON_PIP.md / scripts/setup_ros.sh; quick: 2 utterances, full: 6).
"""

import argparse
import os
import pathlib
import signal
import sys
import tempfile
import time

import numpy as np

from motion_offset import utterance_motion
from ros_graph import spawn, spinning, wait

RATE_HZ = 50.0
TARGET_MS = 20.0
NAMESPACE = f'/bench_say_{os.getpid()}'
TEXTS = ['Hello, I am your robot.', 'Nice to meet you, and welcome to the lab.',
         'Robots that move their arms while they talk are easier to follow.',
         'A beat on every stressed word makes the rhythm visible.',
         'Ask me anything you like.', 'Thank you, and goodbye.']


def measure(texts: list, logdir: pathlib.Path) -> list:
    """Say texts through the node processes; return one dict of measures per utterance."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from audio_common_msgs.msg import AudioDataStamped
    from gesture_synth_interfaces.action import Say
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from gesture_synth.nodes.bridge.conversions import from_time_msg, msg_to_trajectory
    from gesture_synth.nodes.bridge.qos import AUDIO_QOS, JOINT_STATE_QOS, TRAJECTORY_QOS
    domain = 201 + (os.getpid() + 13) % 30
    with open(logdir / 'nodes.log', 'w') as log:
        procs = [spawn('say_node', {}, NAMESPACE, domain, log),
                 spawn('player_node', {'publish_rate_hz': RATE_HZ}, NAMESPACE, domain, log)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    audio, trajs, states, results, names = [], [], [], [], []
    try:
        probe = rclpy.create_node('bench_say_probe', context=ctx, namespace=NAMESPACE)
        clock = probe.get_clock()
        now = (lambda: clock.now().nanoseconds * 1e-9)
        probe.create_subscription(AudioDataStamped, 'audio', lambda m: audio.append(
            (from_time_msg(m.header.stamp), now())), AUDIO_QOS)
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', lambda m: trajs.append(
            msg_to_trajectory(m) + (now(),)), TRAJECTORY_QOS)

        def on_state(m):
            states.append((from_time_msg(m.header.stamp), np.array(m.position)))
            if not names:
                names.extend(m.name)
        probe.create_subscription(JointState, 'joint_states', on_state, JOINT_STATE_QOS)
        client = ActionClient(probe, Say, 'say')
        with spinning(ctx, probe, threads=3):
            if not wait(lambda: client.server_is_ready() and len(states) > 5
                        and probe.count_subscribers('gesture_trajectory') >= 2
                        and probe.count_publishers('audio') >= 1, 90.0):
                raise RuntimeError(f'the nodes did not come up; see {logdir / "nodes.log"}')
            time.sleep(1.0)                   # discovery: the player matches the publisher
            futures = []
            for text in texts:
                sent = client.send_goal_async(Say.Goal(text=text))
                if not wait(sent.done, 30.0) or not sent.result().accepted:
                    raise RuntimeError(f'goal {text!r} was not accepted')
                futures.append(sent.result().get_result_async())
            if not wait(lambda: all(f.done() for f in futures), 30.0 + 10.0 * len(texts)):
                raise RuntimeError(f'the goals did not finish; see {logdir / "nodes.log"}')
            results = [f.result().result for f in futures]
            last = from_time_msg(results[-1].start) + results[-1].duration_s
            wait(lambda: states[-1][0] > last + 0.5, 10.0)
    finally:
        rclpy.shutdown(context=ctx)
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=10.0)
    return _measures(results, audio, trajs, states, names)


def _measures(results, audio, trajs, states, names) -> list:
    stamps = np.array([s for s, _ in states])
    poses = np.array([p for _, p in states])
    idle = poses[0]
    moving = np.abs(poses - idle).max(axis=1) > 0
    out, prev_end = [], None
    for r in results:
        start = r.start.sec + 1e-9 * r.start.nanosec
        first_audio = min((a for a in audio if a[0] >= start - 1e-9), key=lambda a: a[0])
        _, stamp, arrived = min(trajs, key=lambda t: abs(t[1] - start))
        after = (stamps >= start) & moving
        played = stamps[after][0] if after.any() else np.nan
        motion, _ = utterance_motion(stamps, poses, names, [t[:2] for t in trajs], stamp)
        out.append({'duration_s': r.duration_s, 'done': r.done,
                    'stamp_ms': 1e3 * (first_audio[0] - stamp),
                    'motion_ms': 1e3 * motion,
                    'sync_ms': 1e3 * (stamp + motion - first_audio[0]),
                    'played_ms': 1e3 * (played - first_audio[0]),
                    'rest_before': not moving[(stamps < start) & (stamps > start - 0.2)].any(),
                    'audio_late_ms': 1e3 * (first_audio[1] - first_audio[0]),
                    'motion_early_ms': 1e3 * (stamp - arrived),
                    'gap_s': np.nan if prev_end is None else start - prev_end})
        prev_end = start + r.duration_s
    return out


def run(quick: bool) -> str:
    """Return the Markdown table of the sync measures."""
    texts = TEXTS[:2] if quick else TEXTS
    with tempfile.TemporaryDirectory() as tmp:
        rows = measure(texts, pathlib.Path(tmp))
    load = os.getloadavg()[0]
    lines = [f'{len(rows)} queued say goals (espeak-ng en-us), player_node at {RATE_HZ:g} Hz; '
             f'speech_gestures and player_node in their own processes; load average '
             f'{load:.1f} on {os.cpu_count()} cores.', '',
             '| # | speech [s] | audio - motion start stamp [ms] | motion - plan [ms] | '
             'motion - audio [ms] | first moving joint_states - audio start [ms] | '
             'rest before | audio late [ms] | motion early [ms] | gap [s] |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for i, m in enumerate(rows, 1):
        gap = '' if np.isnan(m['gap_s']) else f'{m["gap_s"]:.2f}'
        lines.append(f'| {i} | {m["duration_s"]:.2f} | {m["stamp_ms"]:.3f} | '
                     f'{m["motion_ms"]:+.1f} | {m["sync_ms"]:+.1f} | '
                     f'{m["played_ms"]:.1f} | {"yes" if m["rest_before"] else "no"} | '
                     f'{m["audio_late_ms"]:.1f} | {m["motion_early_ms"]:.0f} | {gap} |')
    stamp = max(abs(m['stamp_ms']) for m in rows)
    sync = np.array([abs(m['sync_ms']) for m in rows])
    worst = max(stamp, float(sync.max()) if np.isfinite(sync).all() else np.inf)
    played = max(abs(m['played_ms']) for m in rows)
    late = max(m['audio_late_ms'] for m in rows)
    lines += ['', f'Sync error: start stamps {stamp:.3f} ms, as played (motion - audio, the '
              f'plan laid onto joint_states) {float(np.max(sync)):.1f} ms; target <= '
              f'{TARGET_MS:g} ms: {"met" if worst <= TARGET_MS else "MISSED"} (first moving '
              f'joint_states tick, the measure before: {played:.1f} ms). Audio chunks arrive at '
              f'most {late:.1f} ms after their stamps (a player that plays on arrival adds that, '
              'plus its own buffer).']
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='2 utterances (CI smoke run)')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
