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

"""Benchmark: end-to-end latency of the live ROS graph, speech sample in -> motion out.

prosody_node, decoder_node and player_node run as processes of their own (real rclpy, real
DDS); audio_source plays a WAV at real-time pace in this process. For every
``gesture_trajectory`` message: *ready latency* = wall time it arrived - wall time of the
speech sample its first point belongs to (stream start + point time). The player plays it at
speech + lag_s, so ready latency must stay below lag_s (*slack* = lag_s - ready latency).
``joint_states`` ticks are timed too (the player's steady rate, the share of ticks heard),
and when the arms first move after the speech starts: the timing windows the tests do not
assert (a loaded machine makes them late; test_ros_chain checks correctness only).

Then the same graph with two CPU hogs beside it (busy processes at the nodes' priority, on
this 2-core machine): the chain keeps its lag, or it falls behind, warns, skips to the
present and reports it on ``diagnostics`` (issue 21's target: caught up within 2 s); the
row shows the catch-ups prosody_node reported, the longest one, the audio they skipped, and
the trajectories the player got late or too late. A last table puts the two runs side by
side: whether the lag held, how far the motion fell behind its speech at worst, the
warnings the nodes logged, the longest catch-up, and the speech lost without a word (the
frames the stream should have minus those heard and those skipped with a warning; more
than 2 frames: something was dropped silently).

Peer, in the same run: the core alone (:class:`gesture_synth.synthesis.live.LiveSynthesizer`, same
20 ms
chunks, same lag budget), whose ready latency is the chunk's end plus its compute time.

Usage: ``python benchmarks/bench_ros_chain.py [--quick]`` (needs the rclpy wheels and
audio_common_msgs of ROS_ON_PIP.md; quick: a 4 s espeak-ng sentence, full: 15 s of the
ZEGGS take if present, else a longer sentence).
"""

import argparse
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import soundfile

from cpu_hogs import cpu_hogs
from ros_graph import spawn, spinning, wait

LAG_S = 1.0
RATE_HZ = 50.0
#: The player's default blend into a new trajectory [s].
BLEND_S = 0.4
ZEGGS = pathlib.Path(os.environ.get('GESTURE_SYNTH_ZEGGS', pathlib.Path(__file__).resolve()
                                    .parents[2] / 'shared' / 'data' / 'zeggs'))
#: Topics of this run under their own namespace (another run may share the domain).
NAMESPACE = f'/bench_{os.getpid()}'
TEXT = ('Robots that move their arms while they talk are easier to follow, and a beat on '
        'every stressed word makes the rhythm visible.')


def speech(folder: pathlib.Path, quick: bool) -> pathlib.Path:
    """Write the WAV to play: an espeak-ng sentence (quick) or 15 s of the ZEGGS take."""
    wav = ZEGGS / '067_Speech_2_x_1_0.wav'
    out = folder / 'speech.wav'
    if not quick and wav.exists():
        y, sr = soundfile.read(wav, dtype='int16')
        soundfile.write(out, y[:15 * sr], sr, subtype='PCM_16')   # temporary, never kept
        return out
    text = TEXT.split(',')[0] if quick else ' '.join([TEXT] * 2)
    subprocess.run([shutil.which('espeak-ng') or 'espeak-ng', '-w', str(out), text],
                   check=True, capture_output=True)
    return out


def _heard(chunks) -> list:
    """Label chunks of the first stream that ended with at least 2 s of frames, or []."""
    stream = []
    for c in chunks:
        if stream and c.start_s != stream[0].start_s:
            stream = []
        stream.append(c)
        if c.end:
            if c.first >= 80:
                return stream
            stream = []
    return []


def _diagnostics(msg, into: dict) -> None:
    """Keep the last values of each status of a DiagnosticArray by status name."""
    for st in msg.status:
        into[st.name] = {kv.key: kv.value for kv in st.values}


def measure_graph(wav: pathlib.Path, logdir: pathlib.Path, hogs: int = 0) -> dict:
    """Play wav through the node processes; return ready latencies [s] and tick periods [s].

    ``hogs`` CPU hogs run while the speech plays; the last diagnostics are returned too.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Int32MultiArray
    from trajectory_msgs.msg import JointTrajectory
    from gesture_synth.nodes.audio_source import AudioSource
    from gesture_synth.nodes.messages import msg_to_labels
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, PROSODY_QOS, TRAJECTORY_QOS
    from gesture_synth.nodes.bridge.conversions import from_time_msg, msg_to_trajectory
    from gesture_synth.robot.rest_pose import load_rest_pose
    domain = 201 + os.getpid() % 30
    with open(logdir / f'nodes_{hogs}.log', 'w') as log:
        procs = [spawn('prosody_node', {'lag_s': LAG_S}, NAMESPACE, domain, log),
                 spawn('decoder_node', {'lag_s': LAG_S}, NAMESPACE, domain, log),
                 spawn('player_node', {'publish_rate_hz': RATE_HZ, 'blend_s': BLEND_S},
                       NAMESPACE, domain, log)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    got = {'trajs': [], 'ticks': [], 'labels': [], 'diag': {}}
    try:
        probe = rclpy.create_node('bench_probe', context=ctx, namespace=NAMESPACE)
        clock = probe.get_clock()
        now = (lambda: clock.now().nanoseconds * 1e-9)

        def traj(m):
            t, stamp = msg_to_trajectory(m)
            got['trajs'].append((stamp, now(), stamp + float(t.times[0])))
        probe.create_subscription(JointTrajectory, 'gesture_trajectory', traj, TRAJECTORY_QOS)
        rest = load_rest_pose()                 # moving = away from the arms' rest pose
        probe.create_subscription(JointState, 'joint_states', lambda m: got['ticks'].append(
            (from_time_msg(m.header.stamp), bool(np.any(np.abs(
                np.array(m.position) - [rest.get(n, 0.0) for n in m.name]) > 1e-3)))),
            JOINT_STATE_QOS)
        probe.create_subscription(Int32MultiArray, 'prosody_labels', lambda m: got[
            'labels'].append(msg_to_labels(m)), PROSODY_QOS)
        probe.create_subscription(DiagnosticArray, 'diagnostics',
                                  lambda m: _diagnostics(m, got['diag']), TRAJECTORY_QOS)
        with spinning(ctx, probe):
            if not wait(lambda: got['ticks'] and probe.count_subscribers('audio') >= 1
                        and probe.count_subscribers('prosody_labels') >= 2, 300.0):
                raise RuntimeError(f'the nodes did not come up; see {logdir}/nodes_{hogs}.log')
            source = AudioSource(context=ctx, namespace=NAMESPACE, parameter_overrides=[
                Parameter('file', value=str(wav))])
            wait(lambda: source._pub.get_subscription_count() >= 1, 10.0)
            time.sleep(0.5)                  # its latched audio_info reaches prosody_node
            got['ticks'].clear()
            with spinning(ctx, source), cpu_hogs(hogs):
                wait(lambda: _heard(got['labels']), soundfile.info(wav).duration + 30.0)
            time.sleep(3.0)                  # the tail's last chunk follows the stream's end
            source.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=60.0)         # a liveness bound (a loaded host starts slowly)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    warnings = sum(line.startswith('[WARN]')
                   for line in (logdir / f'nodes_{hogs}.log').read_text().splitlines())
    heard = sum(len(c.labels) for c in got['labels'])      # every stream's frames
    # the end-of-stream flush (new_stream_gap_s after the audio stops) is not live: drop it
    # a chain that fell behind skipped audio and split the speech into streams: then all of
    # them, from the first one's start
    labels = _heard(got['labels']) or got['labels']
    periods = np.diff(np.array([t for t, _ in got['ticks']]))
    if not labels:                   # every chunk came too late and was skipped
        return {'ready': np.zeros(0), 'tail_late': float('nan'), 'diag': got['diag'],
                'warnings': warnings, 'heard': heard,
                'periods': periods, 'first_motion': float('nan'),
                'tick_share': float('nan'), 'moving_share': float('nan')}
    start = labels[0].start_s
    end = max(c.start_s + c.first * 0.025 for c in labels) - start
    ready = np.array([t - (stamp - LAG_S) for stamp, t, _ in got['trajs']
                      if start <= stamp - LAG_S and t < start + end + LAG_S + 0.5])
    # the tail: the last chunk (the end of the stream) arrived vs its first point's due time
    tail = got['trajs'][-1][1] - got['trajs'][-1][2] if got['trajs'] else float('nan')
    out = {'ready': ready, 'tail_late': tail, 'diag': got['diag'], 'periods': periods,
           'warnings': warnings, 'heard': heard}
    out.update(motion_timing(got['ticks'], start, end))
    return out


def motion_timing(ticks: list, start: float, duration: float) -> dict:
    """Return the timing of one stream's joint_states (windows test_ros_chain once asserted).

    first_motion: first moving tick after the speech start [s] (the player plays at
    speech + lag_s, blending in over blend_s: expected about lag_s - blend_s .. lag_s);
    tick_share: ticks heard / ticks due at publish_rate_hz over the stream;
    moving_share: moving ticks between lag_s and the end of the speech.
    """
    t = np.array([s for s, _ in ticks]) - start
    moving = np.array([m for _, m in ticks])
    after = t >= 0
    first = t[after][np.argmax(moving[after])] if moving[after].any() else float('nan')
    speech = (t > LAG_S) & (t < duration)
    span = t[after][-1] if after.any() else 0.0
    return {'first_motion': float(first), 'tick_share': after.sum() / max(span * RATE_HZ, 1),
            'moving_share': float(np.mean(moving[speech])) if speech.any() else float('nan')}


def measure_core(wav: pathlib.Path) -> np.ndarray:
    """Ready latency [s] of the core alone: chunk end (audio time) + compute time - t_first."""
    from gesture_synth.audio.io import load_audio
    from gesture_synth.synthesis.live import LiveSynthesizer
    from gesture_synth.synthesis.synthesizer import Synthesizer
    synth = Synthesizer.load(None, lag_s=LAG_S)
    y, _ = load_audio(wav)
    live, out = LiveSynthesizer(synth, LAG_S - 0.15), []
    for i in range(0, len(y), 320):
        t0 = time.perf_counter()
        traj = live.push(y[i:i + 320])
        if len(traj):
            out.append((i + 320) / 16000 + time.perf_counter() - t0 - traj.times[0])
    return np.array(out)


def _row(name: str, ready: np.ndarray, ref_p95: float) -> str:
    if not len(ready):
        return f'| {name} | 0 | — | — | — | — | — |'
    p50, p95, mx = np.percentile(ready, 50), np.percentile(ready, 95), ready.max()
    late = np.mean(ready > LAG_S)
    return (f'| {name} | {len(ready)} | {1e3 * p50:.0f} | {1e3 * p95:.0f} | {1e3 * mx:.0f} | '
            f'{100 * late:.0f} % | {p95 / ref_p95:.2f} |')


def run(quick: bool) -> str:
    """Return the Markdown table of the ready latencies (graph vs. core)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        wav = speech(tmp, quick)
        duration = soundfile.info(wav).duration
        core = measure_core(wav)
        graph = measure_graph(wav, tmp)
        load = os.getloadavg()[0]
        hogged = measure_graph(wav, tmp, hogs=2)
        load_hogged = os.getloadavg()[0]
    per = graph['periods']
    lines = [f'Speech {duration:.1f} s, lag_s {LAG_S} s (budget '
             f'{LAG_S - 0.15:.2f} s to the core), load average {load:.1f} on '
             f'{os.cpu_count()} cores.', '',
             '| chain | trajectory chunks | ready p50 [ms] | p95 [ms] | max [ms] | late '
             '(> lag_s) | p95 / core |', '| --- | --- | --- | --- | --- | --- | --- |',
             _row('core alone (LiveSynthesizer, in process)', core, np.percentile(core, 95)),
             _row('ROS graph (3 node processes + DDS)', graph['ready'],
                  np.percentile(core, 95)), '',
             f'joint_states: {len(per) + 1} ticks, period median {1e3 * np.median(per):.1f} ms '
             f'(configured {1e3 / RATE_HZ:.0f} ms), max {1e3 * np.max(per, initial=0):.0f} ms; '
             f'{100 * graph["tick_share"]:.0f} % of the ticks due heard.',
             f'First motion {graph["first_motion"]:.3f} s after the speech start (lag_s '
             f'{LAG_S} s, blend_s {BLEND_S} s: expected {LAG_S - BLEND_S:.2f}..{LAG_S:.2f} s); '
             f'arms moving in {100 * graph["moving_share"]:.0f} % of the ticks from lag_s to '
             f'the end of the speech; {100 * np.mean(graph["ready"] > LAG_S + 0.3):.0f} % of '
             'the trajectory chunks more than 0.3 s late.',
             f'Tail: the last trajectory chunk arrived {graph["tail_late"]:+.3f} s after its '
             'first point was due (> 0: late, the player joins it; the audio simply stops).',
             _diagnostics_line(graph), '',
             _hog_table(hogged, np.percentile(core, 95), load_hogged), '',
             _hold_table({'idle': graph, 'two CPU hogs': hogged}, duration)]
    return '\n'.join(lines)


#: Frames a stream may lack for rounding (the resampler's and the last frame's) [frames].
ROUNDING_FRAMES = 2


def _hold_table(runs: dict, duration: float) -> str:
    """Return the idle and the hogged run side by side: lag, lateness, warnings, losses.

    *Lost unwarned*: the speech's frames minus the frames heard on prosody_labels (gaps
    filled with silence count as heard: they were warned about) minus the audio skipped to
    catch up (warned about too); *lag held*: no catch-up, no trajectory later than lag_s,
    none the player dropped as too late; late and too late trajectories as the player
    reported them on diagnostics (a late one it joins, a too late one it drops with a
    warning).
    """
    lines = ['| chain | lag held | max behind the speech [s] | warnings | catch-ups | '
             'longest catch-up [s] | audio skipped [s] | trajectories late / too late | '
             'lost unwarned [frames] | max behind / idle |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    ref = None
    for name, g in runs.items():
        audio = next((v for k, v in g['diag'].items() if k.endswith('audio input')), {})
        player = next((v for k, v in g['diag'].items() if k.endswith('playback')), {})
        catch_ups = int(audio.get('catch_ups', 0))
        skipped = float(audio.get('skipped_s', 0.0))
        behind = float(np.max(g['ready'])) if len(g['ready']) else float('nan')
        ref = behind if ref is None else ref
        held = catch_ups == 0 and behind <= LAG_S and not int(player.get('expired', 0))
        lost = round(duration / 0.025) - g['heard'] - round(skipped / 0.025)
        longest = float(audio.get('longest_catch_up_s', 0.0))
        caught = ('not caught up' if catch_ups and not longest > 0.0 else f'{longest:.2f}')
        lines.append(f'| {name} | {"yes" if held else "no"} | {behind:.2f} | {g["warnings"]} | '
                     f'{catch_ups} | {caught} | {skipped:.2f} | {player.get("late", "?")} / '
                     f'{player.get("expired", "?")} of {player.get("trajectories", "?")} | '
                     f'{max(lost, 0)} | '
                     f'{behind / ref:.2f} |')
    return '\n'.join([f'Lag {LAG_S} s; target under load: the lag held, or warned and caught '
                      'up within 2 s, nothing lost unwarned (at most '
                      f'{ROUNDING_FRAMES} frames of rounding).', ''] + lines)


def _diagnostics_line(graph: dict) -> str:
    """Return what prosody_node and player_node reported on diagnostics, in one line."""
    audio = next((v for k, v in graph['diag'].items() if k.endswith('audio input')), {})
    player = next((v for k, v in graph['diag'].items() if k.endswith('playback')), {})
    return (f'prosody_node diagnostics: {audio.get("catch_ups", "?")} catch-up(s), longest '
            f'{audio.get("longest_catch_up_s", "?")} s, {audio.get("skipped_s", "?")} s of '
            f'audio skipped, worst {audio.get("worst_late_s", "?")} s behind; player_node: '
            f'{player.get("late", "?")} of {player.get("trajectories", "?")} trajectories '
            f'late, {player.get("expired", "?")} too late to play.')


def _hog_table(graph: dict, ref_p95: float, load: float) -> str:
    """Return the rows of the graph under two CPU hogs, with what diagnostics reported."""
    audio = next((v for k, v in graph['diag'].items() if k.endswith('audio input')), {})
    catch_ups = int(audio.get('catch_ups', 0))
    longest = float(audio.get('longest_catch_up_s', 'nan'))
    if catch_ups == 0 and not np.any(graph['ready'] > LAG_S):
        verdict = 'kept its lag'
    elif catch_ups and not longest > 0.0:      # the only catch-up had not ended
        verdict = (f'fell behind {catch_ups} time(s) and had not caught up when the speech '
                   'ended (over the 2 s target)')
    else:
        verdict = (f'fell behind {catch_ups} time(s), longest catch-up {longest:.2f} s '
                   f'({"within" if longest <= 2.0 else "over"} the 2 s target)')
    return '\n'.join([
        f'Under two CPU hogs (load average {load:.1f}): {verdict}.', '',
        '| chain | trajectory chunks | ready p50 [ms] | p95 [ms] | max [ms] | late '
        '(> lag_s) | p95 / core |', '| --- | --- | --- | --- | --- | --- | --- |',
        _row('ROS graph + 2 CPU hogs', graph['ready'], ref_p95), '',
        _diagnostics_line(graph) + f' First motion {graph["first_motion"]:.3f} s after the '
        'speech start.'])


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='a 4 s sentence (CI smoke run)')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
