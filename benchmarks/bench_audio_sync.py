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

- *sound - plan*: when the speech was heard at the sink - when the plan puts it (the
  start stamp + the playout delay), from the cross-correlation of the envelope of its
  first 0.5 s of sound with the recording's;
- *motion - plan*: how far the joint_states stream trails its plan (the gesture_trajectory
  + the same delay, linearly interpolated as the player does): the shift that lays the plan
  best onto the stream's stamped poses over the first 0.5 s of planned motion (least
  squares, 0.1 ms steps within +-0.5 s; motion_offset.py, bench_say's too), the
  counterpart of the sound's envelope match;
- *sound - motion*: the first minus the second: the speech's onset against the arms' motion,
  each measured from where the one plan puts it (targets on it).

Beside them, per utterance: *first moving tick - plan*, the stamp of the first joint_states
tick that differs from the rest pose - where the plan leaves its first pose (the measure
before: a stream that carries the plan's exact pose at every stamp still scores 0-20 ms on
it at 50 Hz, where the onset falls between ticks, and exactly one tick if a tick fell on the
onset, whose pose is the unmoved one; it says where the ticks fall, not how late the motion
is); and per run *tick published - stamp*, the median of player_node's own
``tick_offset_median_ms`` (its timer callbacks against their stamps: a driver that moves on
arrival, as dynamixel_arms does, is that much later, plus the transport).

Two loudspeakers, in one run: audio_player (each chunk at its stamp + ``playout_delay_s``;
player_node's ``delay_s`` the same), and a naive peer that writes each chunk to a blocking
PortAudio stream as it arrives (the way ros-drivers/audio_common's ``audio_play`` feeds its
sink), with the motion not delayed. The ratio is the peer's median |sound - motion| over
audio_player's.

Usage: ``python benchmarks/bench_audio_sync.py [--quick] [--delay S] [--each]`` (quick: 1
text and the WAV per player; full: 6 texts and the WAV 3 times; each: a line per utterance
too). Needs the rclpy wheels and interfaces (scripts/setup_ros.sh) and pulseaudio,
pulseaudio-utils, libasound2-plugins.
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

from motion_offset import utterance_motion
from ros_graph import spawn, spinning, wait

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the tests' sound server and recorder
from soundserver import PulseServer, SINK_RATE, SinkRecorder  # noqa: E402

RATE_HZ = 50.0
DELAY_S = 0.25
SAY_RATE = 22050
#: Loud enough to be speech: where an utterance's audio starts.
THRESHOLD = 0.02
#: The sound is looked for this far either side of where it is due [s] (the naive peer's
#: sound trails by its arrival delay plus up to its 200 ms buffer, more under load).
MAX_LAG_S = 1.0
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


def measure(player: str, goals: list, server, logdir: pathlib.Path,
            delay_s: float = DELAY_S) -> tuple:
    """Say the goals with ``player`` ('audio_player' or 'naive'); one dict per utterance.

    Returns (the dicts, the chunks audio_player dropped as late, the median of player_node's
    reported tick offsets [ms]).
    """
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context
    from audio_common_msgs.msg import AudioDataStamped
    from gesture_synth_interfaces.action import Say
    from sensor_msgs.msg import JointState
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory
    from gesture_synth.nodes.bridge.conversions import from_time_msg, msg_to_trajectory
    from gesture_synth.nodes.bridge.qos import AUDIO_QOS, JOINT_STATE_QOS, TRAJECTORY_QOS
    domain = 201 + (os.getpid() + 17) % 30
    delay = delay_s if player == 'audio_player' else 0.0
    with open(logdir / f'{player}.log', 'w') as log:
        procs = [spawn('say_node', {}, NAMESPACE, domain, log),
                 spawn('player_node', {'publish_rate_hz': RATE_HZ, 'delay_s': delay},
                       NAMESPACE, domain, log)]
        if player == 'audio_player':
            procs.append(spawn('audio_player', {'playout_delay_s': delay, 'lag_s': 0.0,
                                                'sample_rate': SAY_RATE}, NAMESPACE, domain,
                               log))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    audio, states, results, trajs, diagnostics, names = [], [], [], [], [], []
    naive = NaivePlayer(SAY_RATE) if player == 'naive' else None
    try:
        probe = rclpy.create_node('bench_audio_probe', context=ctx, namespace=NAMESPACE)

        def on_audio(m):
            audio.append((from_time_msg(m.header.stamp), bytes(m.audio.data)))
            if naive is not None:
                naive.take(m)
        probe.create_subscription(AudioDataStamped, 'audio', on_audio, AUDIO_QOS)

        def on_state(m):
            states.append((from_time_msg(m.header.stamp), np.array(m.position)))
            if not names:
                names.extend(m.name)
        probe.create_subscription(JointState, 'joint_states', on_state, JOINT_STATE_QOS)
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', lambda m: trajs.append(
            msg_to_trajectory(m)), TRAJECTORY_QOS)
        probe.create_subscription(DiagnosticArray, 'diagnostics', lambda m: diagnostics.append(
            {kv.key: kv.value for kv in m.status[0].values}), 10)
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
            time.sleep(1.5 + delay)
    finally:
        if naive is not None:
            naive.close()
        rclpy.shutdown(context=ctx)
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=10.0)
    rows = _measures(results, [g for g, _ in goals], audio, states, names, trajs, rec, delay)
    # player_node reports on the same topic: audio_player's count is the last that has one
    counts = [d['dropped_late'] for d in diagnostics if 'dropped_late' in d]
    late = int(counts[-1]) if counts else 0
    offset = _median([float(d['tick_offset_median_ms']) for d in diagnostics
                      if 'tick_offset_median_ms' in d][1:])     # (the first: before a lock)
    return rows, late, offset


def _utterance_audio(audio: list, start: float, duration: float) -> np.ndarray:
    """Return an utterance's published samples, from its start stamp on [float, SAY_RATE]."""
    parts = [np.frombuffer(data, '<i2') / 32768.0 for stamp, data in sorted(audio)
             if start - 1e-6 <= stamp < start + duration]
    return np.concatenate(parts) if parts else np.zeros(0)


def _sound_error(x: np.ndarray, rec, due_s: float) -> float:
    """Return when the speech x was heard - when it was due [s], by cross-correlation.

    The envelope of the first 0.5 s after x's onset is matched against the recording's
    (resampled to x's rate) within +-MAX_LAG_S of where it is due (the waveform's own
    correlation peaks a pitch period off); NaN if nothing like it was heard there.
    """
    from scipy.signal import resample_poly
    loud = np.flatnonzero(np.abs(x) > THRESHOLD)
    if not len(loud) or rec.t0 is None:
        return np.nan
    k0 = int(loud[0])
    ref = x[k0:k0 + SAY_RATE // 2]
    due = due_s + k0 / SAY_RATE
    at = int(round((due - rec.time_of(0)) * SINK_RATE))          # near the sample due, then
    at -= int(round((rec.time_of(at) - due) * SINK_RATE))        # on it (the sink's clock)
    pad = int(MAX_LAG_S * SINK_RATE)
    lo = at - pad
    seg = rec.samples[max(0, lo):at + pad + int(0.5 * SINK_RATE)]
    if lo < 0 or len(seg) < 2 * pad:
        return np.nan
    seg = _envelope(resample_poly(seg, SAY_RATE, SINK_RATE))
    ref = _envelope(ref)
    corr = np.correlate(seg - seg.mean(), ref - ref.mean(), mode='valid')
    best = int(np.argmax(corr))
    if np.corrcoef(seg[best:best + len(ref)], ref)[0, 1] < 0.8:
        return np.nan                                   # not heard there (dropped?)
    return float(rec.time_of(lo + best * SINK_RATE / SAY_RATE)) - due


def _envelope(x: np.ndarray) -> np.ndarray:
    """Return the 2 ms moving RMS of x (matched without the pitch periods' ambiguity)."""
    n = max(1, int(0.002 * SAY_RATE))
    return np.sqrt(np.convolve(x * x, np.ones(n) / n, mode='same'))


def _measures(results, kinds, audio, states, names, trajs, rec, delay: float) -> list:
    stamps = np.array([s for s, _ in states])
    poses = np.array([p for _, p in states])
    out = []
    for kind, r in zip(kinds, results):
        start = from_stamp(r.start)
        x = _utterance_audio(audio, start, r.duration_s)
        sound = _sound_error(x, rec, start + delay)
        motion, first = utterance_motion(stamps, poses, names, trajs, start, delay)
        out.append({'kind': kind, 'duration_s': r.duration_s,
                    'plan_ms': 1e3 * sound, 'tick_ms': 1e3 * motion,
                    'motion_ms': 1e3 * (sound - motion), 'first_ms': 1e3 * first})
    return out


def from_stamp(stamp) -> float:
    """Return a builtin_interfaces/Time in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def _median(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else np.nan


def _ms(value: float, sign: str = '+') -> str:
    """Return a cell of milliseconds, '-' when not measured."""
    return f'{value:{sign}.1f}' if np.isfinite(value) else '-'


def _row(name: str, kind: str, rows: list, offset: float, late: str) -> tuple:
    sel = [m for m in rows if m['kind'] == kind]
    motion = np.array([m['motion_ms'] for m in sel])
    heard = np.isfinite(motion)
    a = np.abs(motion[heard])
    med = float(np.median(a)) if len(a) else np.nan
    p95 = float(np.percentile(a, 95)) if len(a) else np.nan
    line = (f'| {name} | {kind} | {heard.sum()}/{len(sel)} | {_ms(med, "")} | '
            f'{_ms(p95, "")} | {_ms(_median([m["plan_ms"] for m in sel]))} | '
            f'{_ms(_median([m["tick_ms"] for m in sel]))} | '
            f'{_ms(_median([m["first_ms"] for m in sel]))} | {_ms(offset)} | {late} |')
    return line, med, p95


def run(quick: bool, delay_s: float = DELAY_S, each: bool = False) -> str:
    """Return the Markdown table of the sound-to-motion offsets (``delay_s``: the playout).

    ``each``: one line per utterance follows the table.
    """
    goals = _goals(TEXTS[:1] if quick else TEXTS, 1 if quick else 3)
    rows = {}
    with tempfile.TemporaryDirectory(prefix='bench_audio_') as tmp, PulseServer() as server:
        for player in ('audio_player', 'naive'):
            rows[player] = measure(player, goals, server, pathlib.Path(tmp), delay_s)
    load = os.getloadavg()[0]
    lines = [f'{len(goals)} say goals per loudspeaker (espeak-ng texts, and {WAV.name} as '
             f'goal audio), PulseAudio null sink recorded at {SINK_RATE} Hz, player_node at '
             f'{RATE_HZ:g} Hz; nodes in their own processes; load average {load:.1f} on '
             f'{os.cpu_count()} cores.', '',
             '| loudspeaker | speech | measured | median abs(sound - motion) [ms] | p95 [ms] | '
             'median sound - plan [ms] | median motion - plan [ms] | '
             'median first moving tick - plan [ms] | tick published - stamp [ms] | '
             'chunks dropped late |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    stats = {}
    for player, name in (('audio_player', f'audio_player (delay {delay_s:g} s)'),
                         ('naive', 'naive: play on arrival')):
        measured, late, offset = rows[player]
        for kind in ('say', 'wav'):
            line, med, p95 = _row(name, kind, measured, offset,
                                  str(late) if player == 'audio_player' else 'none')
            lines.append(line)
            stats[player, kind] = (med, p95)
    verdict = []
    for kind in ('say', 'wav'):
        med, p95 = stats['audio_player', kind]
        ok = med <= TARGETS_MS[0] and p95 <= TARGETS_MS[1]
        ratio = stats['naive', kind][0] / med if med > 0 else np.inf
        peer = (f'the naive peer is {ratio:.1f}x off' if np.isfinite(stats['naive', kind][0])
                else 'the naive peer not measured')
        verdict.append(f'{kind}: median {med:.1f} ms, p95 {p95:.1f} ms '
                       f'({"met" if ok else "MISSED"}); {peer}')
    lines += ['', f'Targets: median <= {TARGETS_MS[0]:g} ms, p95 <= {TARGETS_MS[1]:g} ms. '
              + '; '.join(verdict) + '.']
    if each:
        lines += [''] + [f'{player} {m["kind"]} {m["duration_s"]:.1f} s: sound - plan '
                         f'{m["plan_ms"]:+.1f}, motion - plan {m["tick_ms"]:+.1f}, first '
                         f'moving tick - plan {m["first_ms"]:+.1f} ms'
                         for player in rows for m in rows[player][0]]
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='2 utterances per loudspeaker')
    parser.add_argument('--delay', type=float, default=DELAY_S,
                        help=f'playout delay [s] (default {DELAY_S:g})')
    parser.add_argument('--each', action='store_true', help='one line per utterance too')
    args = parser.parse_args(argv)
    print(run(args.quick, args.delay, args.each))
    return 0


if __name__ == '__main__':
    sys.exit(main())
