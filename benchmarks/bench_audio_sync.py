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

"""Benchmark: sound at the loudspeaker against the arms (targets: median <= 10, p95 <= 20 ms).

A private PulseAudio server with a null sink stands in for the loudspeaker
(test/soundserver.py); its monitor is recorded with the wall time of every sample.
speech_gestures, player_node and the loudspeaker run as processes of their own (real rclpy,
real DDS); this process sends ``say`` goals (espeak-ng texts, and the audio of a WAV file)
and records ``audio`` and ``joint_states``. Per utterance:

- *sound - motion*: the speech's onset at the sink - the stamp of the first moving
  joint_states tick (what the issue asks; a 50 Hz player adds 0-20 ms of tick), with the
  silence that opens the utterance's own audio taken off the sound's side;
- *sound - plan*: the same onset - where it should be heard (start stamp + the silence +
  playout delay), the error of the sound alone (no tick in it).

Two loudspeakers, in one run: audio_player (each chunk at its stamp + ``playout_delay_s``;
player_node's ``delay_s`` the same), and a naive peer that writes each chunk to a blocking
PortAudio stream as it arrives (the way ros-drivers/audio_common's ``audio_play`` feeds its
sink), with the motion not delayed. The ratio is the peer's median |sound - motion| over
audio_player's.

Usage: ``python benchmarks/bench_audio_sync.py [--quick]`` (quick: 1 text and the WAV per
player; full: 6 texts and the WAV 3 times). Needs the rclpy wheels and interfaces
(scripts/setup_ros.sh) and pulseaudio, pulseaudio-utils, libasound2-plugins.
"""

import argparse
import os
import pathlib
import queue
import signal
import sys
import tempfile
import threading
import time

import numpy as np

from ros_graph import spawn, spinning, wait

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the tests' sound server and recorder
from soundserver import onsets, PulseServer, SINK_RATE, SinkRecorder  # noqa: E402

RATE_HZ = 50.0
DELAY_S = 0.25
SAY_RATE = 22050
#: Loud enough to be speech, at the sink and in the published audio alike.
THRESHOLD = 0.02
TARGETS_MS = (10.0, 20.0)
NAMESPACE = f'/bench_audio_{os.getpid()}'
TEXTS = ['Hello, I am your robot.', 'Nice to meet you, and welcome to the lab.',
         'Robots that move their arms while they talk are easier to follow.',
         'A beat on every stressed word makes the rhythm visible.',
         'Ask me anything you like.', 'Thank you, and goodbye.']
WAV = REPO / 'examples' / 'hello.wav'
#: The peer's buffer [s]: GStreamer's audio sinks' default buffer-time (audio_play's
#: pulsesink / alsasink), 200 ms.
PEER_BUFFER_S = 0.2


class NaivePlayer:
    """The peer: each chunk written to a blocking output stream as it arrives."""

    def __init__(self, rate: int):
        import sounddevice
        self._stream = sounddevice.OutputStream(samplerate=rate, channels=1, dtype='int16',
                                                latency=PEER_BUFFER_S)
        self._stream.start()
        self._chunks = queue.Queue()
        self._thread = threading.Thread(target=self._write, daemon=True)
        self._thread.start()

    def take(self, msg) -> None:
        """Subscription callback: queue the chunk for the writer."""
        self._chunks.put(np.frombuffer(bytes(msg.audio.data), '<i2').reshape(-1, 1))

    def _write(self) -> None:
        while True:
            chunk = self._chunks.get()
            if chunk is None:
                return
            self._stream.write(chunk)

    def close(self) -> None:
        """Stop the writer and the stream."""
        self._chunks.put(None)
        self._thread.join(timeout=5.0)
        self._stream.close()


def _goals(texts: list, wav_times: int) -> list:
    """Return the goals' fields: the texts, then the WAV's audio ``wav_times`` times."""
    import soundfile
    pcm, rate = soundfile.read(str(WAV), dtype='int16')
    audio = {'audio': pcm.tobytes(), 'sample_rate': int(rate), 'channels': 1,
             'sample_format': 'S16LE'}
    return [('say', {'text': t}) for t in texts] + [('wav', audio)] * wav_times


def measure(player: str, goals: list, server, logdir: pathlib.Path) -> list:
    """Say the goals with ``player`` ('audio_player' or 'naive'); one dict per utterance."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from audio_common_msgs.msg import AudioDataStamped
    from gesture_synth_interfaces.action import Say
    from sensor_msgs.msg import JointState
    from gesture_synth.nodes.ros_bridge import AUDIO_QOS, from_time_msg, JOINT_STATE_QOS
    domain = 201 + (os.getpid() + 17) % 30
    delay = DELAY_S if player == 'audio_player' else 0.0
    with open(logdir / f'{player}.log', 'w') as log:
        procs = [spawn('say_node', {}, NAMESPACE, domain, log),
                 spawn('player_node', {'publish_rate_hz': RATE_HZ, 'delay_s': delay},
                       NAMESPACE, domain, log)]
        if player == 'audio_player':
            procs.append(spawn('audio_player', {'playout_delay_s': DELAY_S, 'lag_s': 0.0,
                                                'sample_rate': SAY_RATE}, NAMESPACE, domain,
                               log))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    audio, states, results = [], [], []
    naive = NaivePlayer(SAY_RATE) if player == 'naive' else None
    try:
        probe = rclpy.create_node('bench_audio_probe', context=ctx, namespace=NAMESPACE)

        def on_audio(m):
            audio.append((from_time_msg(m.header.stamp), bytes(m.audio.data)))
            if naive is not None:
                naive.take(m)
        probe.create_subscription(AudioDataStamped, 'audio', on_audio, AUDIO_QOS)
        probe.create_subscription(JointState, 'joint_states', lambda m: states.append(
            (from_time_msg(m.header.stamp), np.array(m.position))), JOINT_STATE_QOS)
        client = ActionClient(probe, Say, 'say')
        with spinning(ctx, probe, threads=3), SinkRecorder(server) as rec:
            if not wait(lambda: client.server_is_ready() and len(states) > 5
                        and probe.count_subscribers('audio') >= 1 + (naive is None), 300.0):
                raise RuntimeError(f'the nodes did not come up: {client.server_is_ready()}, '
                                   f'{len(states)} joint_states, '
                                   f'{probe.count_subscribers("audio")} audio subscribers; '
                                   + (logdir / f'{player}.log').read_text()[-2000:])
            time.sleep(1.0)
            futures = []
            for _, fields in goals:
                sent = client.send_goal_async(Say.Goal(**fields))
                if not wait(sent.done, 30.0) or not sent.result().accepted:
                    raise RuntimeError('a goal was not accepted')
                futures.append(sent.result().get_result_async())
            if not wait(lambda: all(f.done() for f in futures), 30.0 + 10.0 * len(goals)):
                raise RuntimeError(f'the goals did not finish; see {logdir}/{player}.log')
            results = [f.result().result for f in futures]
            time.sleep(1.0 + delay)
    finally:
        if naive is not None:
            naive.close()
        rclpy.shutdown(context=ctx)
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=10.0)
    return _measures(results, [g for g, _ in goals], audio, states, rec, delay)


def _source_onset(audio: list, start: float, duration: float) -> float:
    """Return the silence [s] that opens an utterance's published audio (stamps + samples)."""
    for stamp, data in sorted(audio):
        if start - 1e-6 <= stamp < start + duration:
            x = np.frombuffer(data, '<i2') / 32768.0
            loud = np.flatnonzero(np.abs(x) > THRESHOLD)
            if len(loud):
                return stamp + loud[0] / SAY_RATE - start
    return np.nan


def _measures(results, kinds, audio, states, rec, delay: float) -> list:
    stamps = np.array([s for s, _ in states])
    poses = np.array([p for _, p in states])
    moving = np.abs(poses - poses[0]).max(axis=1) > 0
    loud = onsets(rec.samples, SINK_RATE, threshold=THRESHOLD, min_silence_s=0.0)
    heard_at = rec.time_of(np.array(loud)) if loud else np.array([])
    out = []
    for kind, r in zip(kinds, results):
        start = from_stamp(r.start)
        lead = _source_onset(audio, start, r.duration_s)
        window = heard_at[(heard_at >= start) & (heard_at < start + r.duration_s)]
        after = stamps[(stamps >= start) & moving]
        sound = window[0] - lead if len(window) else np.nan
        motion = after[0] if len(after) else np.nan
        out.append({'kind': kind, 'duration_s': r.duration_s, 'lead_ms': 1e3 * lead,
                    'motion_ms': 1e3 * (sound - motion),
                    'plan_ms': 1e3 * (sound - (start + delay))})
    return out


def from_stamp(stamp) -> float:
    """Return a builtin_interfaces/Time in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def _row(name: str, kind: str, rows: list) -> tuple:
    sel = [m for m in rows if m['kind'] == kind]
    motion = np.array([m['motion_ms'] for m in sel])
    plan = np.array([m['plan_ms'] for m in sel])
    heard = np.isfinite(motion)
    a = np.abs(motion[heard])
    med = float(np.median(a)) if len(a) else np.nan
    p95 = float(np.percentile(a, 95)) if len(a) else np.nan
    line = (f'| {name} | {kind} | {heard.sum()}/{len(sel)} | {med:.1f} | {p95:.1f} | '
            f'{np.nanmedian(motion) if heard.any() else np.nan:+.1f} | '
            f'{np.nanmedian(plan) if heard.any() else np.nan:+.1f} |')
    return line, med, p95


def run(quick: bool) -> str:
    """Return the Markdown table of the sound-to-motion offsets."""
    goals = _goals(TEXTS[:1] if quick else TEXTS, 1 if quick else 3)
    rows = {}
    with tempfile.TemporaryDirectory(prefix='bench_audio_') as tmp, PulseServer() as server:
        for player in ('audio_player', 'naive'):
            rows[player] = measure(player, goals, server, pathlib.Path(tmp))
    load = os.getloadavg()[0]
    lines = [f'{len(goals)} say goals per loudspeaker (espeak-ng texts, and {WAV.name} as '
             f'goal audio), PulseAudio null sink recorded at {SINK_RATE} Hz, player_node at '
             f'{RATE_HZ:g} Hz; nodes in their own processes; load average {load:.1f} on '
             f'{os.cpu_count()} cores.', '',
             '| loudspeaker | speech | heard | median abs(sound - motion) [ms] | p95 [ms] | '
             'median sound - motion [ms] | median sound - plan [ms] |',
             '| --- | --- | --- | --- | --- | --- | --- |']
    stats = {}
    for player, name in (('audio_player', f'audio_player (delay {DELAY_S:g} s)'),
                         ('naive', 'naive: play on arrival')):
        for kind in ('say', 'wav'):
            line, med, p95 = _row(name, kind, rows[player])
            lines.append(line)
            stats[player, kind] = (med, p95)
    verdict = []
    for kind in ('say', 'wav'):
        med, p95 = stats['audio_player', kind]
        ok = med <= TARGETS_MS[0] and p95 <= TARGETS_MS[1]
        ratio = stats['naive', kind][0] / med if med > 0 else np.inf
        verdict.append(f'{kind}: median {med:.1f} ms, p95 {p95:.1f} ms '
                       f'({"met" if ok else "MISSED"}); the naive peer is {ratio:.1f}x off')
    lines += ['', f'Targets: median <= {TARGETS_MS[0]:g} ms, p95 <= {TARGETS_MS[1]:g} ms. '
              + '; '.join(verdict) + '. "sound - plan" is the sound alone against stamp + '
              'delay (no joint_states tick in it).']
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='2 utterances per loudspeaker')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
