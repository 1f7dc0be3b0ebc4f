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

"""Benchmark: the live timing — quality against lag, per-frame cost, algorithmic latency.

For lags L in {0.25, 0.5, 1, 2, 4} s the shipped model streams held-out takes of a
synthetic speaker (made on the fly, seed 99) in 25 ms chunks. Reported per lag:

- frame-wise agreement of the streamed prosody labels and of the streamed gesture labels
  with offline Viterbi on the same (running-normalised) features;
- duration KL and kinetic-energy RMSE (eq. 29) of the streamed motion against the real one,
  and whether it follows the speech (intensity–log KE r and KE in pauses ÷ in speech, from
  :mod:`gesture_synth.evaluation.follow`), beside the offline plan (the peer: unbounded lag,
  exact decoding);
- per-frame processing time (median, p99) of prosody (features + labeller), of decoding
  (HSMM + unit selection + smoothing) and of the whole chain, beside the offline
  per-frame cost;
- algorithmic latency: the largest delay from a speech sample to its joint sample;
- the per-frame times at lag 1 s of the first take's first 20 s (quick) or 60 s fed in real
  time, a chunk every 25 ms as a microphone gives them, beside the same speech in the
  tight loop of the rows above: the frames of a paced chain find colder caches;
- beside them, the peer of that rise: the same two feeds with fixed numpy work instead of
  the chain (one and twenty rffts of a frame), what this machine charges any Python process
  that waits 25 ms between frames.

``--hogs N`` runs N busy processes beside it (at its priority) and ``--nice K`` then adds K
to its niceness (negative, as root: a priority above the hogs', as a robot runs its control
loop; :mod:`cpu_hogs`): the per-frame times under load.

Usage: ``python benchmarks/bench_streaming.py [--quick] [--hogs N] [--nice K]``.
"""

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

from gesture_synth.evaluation import metrics
from gesture_synth.audio.io import load_speech
from gesture_synth.motion.bvh import read_bvh
from gesture_synth.corpus.synthetic import make_corpus
from gesture_synth.evaluation.paper import load_held_out
from gesture_synth.synthesis.live import LiveSynthesizer
from gesture_synth.evaluation.follow import evaluate_follow
from gesture_synth.motion.arm import arm_motion
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_LENGTH, HOP_S, WORKING_SR
from gesture_synth.motion.trajectory import join_trajectories
from gesture_synth.model.training import find_recordings

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'test'))
from live_twin import offline_twin  # noqa: E402  (the tests' reference of the live chain)

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from cpu_hogs import cpu_hogs, set_niceness  # noqa: E402

LAGS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: Speech fed in real time for the paced rows [s] (quick, full).
PACED_S = (20.0, 60.0)
#: Frames of the fixed-work peer of the paced rows (10 s at each pace).
FLOOR_FRAMES = 400


def frame_labels(segments, n):
    """Expand (state, start, n) segments to one label per frame."""
    out = np.full(n, -1)
    for s, a, k in segments:
        out[a:a + k] = s
    return out


def wait_for_frame(start: float, k: int) -> None:
    """Sleep until frame ``k`` of a feed started at ``start`` is due (a chunk per 25 ms)."""
    time.sleep(max(0.0, start + k * HOP_S - time.perf_counter()))


def stream_take(synth, y, lag_s, *, paced: bool = False):
    """Stream one take in 25 ms chunks; return live object, trajectory, timings, latency.

    ``paced`` feeds a chunk every 25 ms of the clock, as a microphone gives them, instead of
    each as soon as the last is done.
    """
    live = LiveSynthesizer(synth, lag_s)
    t_pros, t_dec, t_all, parts, latency = [], [], [], [], 0.0
    sent = 0
    start = time.perf_counter()
    for i in range(0, len(y), HOP_LENGTH):
        if paced:
            wait_for_frame(start, i // HOP_LENGTH)
        t0 = time.perf_counter()
        labels, env = live.prosody.push(y[i:i + HOP_LENGTH])
        t1 = time.perf_counter()
        piece = live.decoder.push(labels, env, live.prosody.last_intensity)
        t2 = time.perf_counter()
        live.labels.extend(labels)
        t_pros.append(t1 - t0)
        t_dec.append(t2 - t1)
        t_all.append(t2 - t0)
        parts.append(piece)
        sent += len(piece)
        audio_s = min(i + HOP_LENGTH, len(y)) / WORKING_SR
        if len(piece):
            latency = max(latency, audio_s - piece.times[0])
    parts.append(live.flush())
    traj = join_trajectories(parts, synth.model.channel_names)
    return live, traj, np.array(t_pros), np.array(t_dec), np.array(t_all), latency


def score(y, real, traj, ref_segments, segments, fps):
    """Duration KL, KE RMSE, r and pause ratio of one synthesized take (real motion, speech)."""
    n = min(len(real), len(traj))
    e_o = metrics.kinetic_energy(real[:n].reshape(n, -1))
    e_s = metrics.kinetic_energy(traj.positions[:n])
    follow = evaluate_follow(y, WORKING_SR, traj.positions, fps)
    return (metrics.duration_kl([k for _, _, k in ref_segments], [k for _, _, k in segments]),
            metrics.kinetic_energy_rmse(e_o, e_s), follow['intensity_logke_r'],
            follow['pause_ke_ratio'])


def run(quick: bool = False) -> str:
    """Run the benchmark and return its Markdown tables."""
    synth = Synthesizer.load(None)
    with tempfile.TemporaryDirectory() as tmp:
        make_corpus(tmp, minutes=1 if quick else 4, seed=99, progress=False)
        recs = find_recordings(pathlib.Path(tmp))[:1 if quick else 3]
        takes = [load_held_out(r, synth) for r in recs]
        audio = [load_speech(r.wav)[0] for r in recs]
        for r, t in zip(recs, takes):
            t.real = arm_motion(read_bvh(r.bvh)).angles
    lags = LAGS[:3] if quick else LAGS
    offline, t_off = [], 0.0
    for y in audio:
        t0 = time.perf_counter()
        offline.append(offline_twin(synth, y))
        t_off += time.perf_counter() - t0
    n_frames = sum(len(o[0]) for o in offline)
    off_scores = [score(y, t.real, o[2], t.ref_segments, o[1], t.fps)
                  for y, t, o in zip(audio, takes, offline)]
    rows = []
    for lag in lags:
        agree_p, agree_g, kl, rmse, tp, td, ta, lat = [], [], [], [], [], [], [], 0.0
        follow_r, pause = [], []
        for y, take, (labels, segs, _) in zip(audio, takes, offline):
            live, traj, p, d, a, latency = stream_take(synth, y, lag)
            lab = np.asarray(live.labels)
            agree_p.append(np.mean(lab == labels[:len(lab)]))
            est = frame_labels(live.segments, len(labels))
            agree_g.append(np.mean(est == frame_labels(segs, len(labels))))
            k, r, fr, pr = score(y, take.real, traj, take.ref_segments, list(live.segments),
                                 take.fps)
            kl.append(k)
            rmse.append(r)
            follow_r.append(fr)
            pause.append(pr)
            tp.append(p)
            td.append(d)
            ta.append(a)
            lat = max(lat, latency)
        tp, td, ta = (np.concatenate(x) * 1e3 for x in (tp, td, ta))
        rows.append((lag, np.mean(agree_p), np.mean(agree_g), np.mean(kl), np.mean(rmse),
                     np.median(tp), np.percentile(tp, 99), np.median(td), np.percentile(td, 99),
                     np.median(ta), np.percentile(ta, 99), lat, np.nanmean(follow_r),
                     np.nanmean(pause)))
    off_kl = np.mean([s[0] for s in off_scores])
    off_rmse = np.mean([s[1] for s in off_scores])
    off_r = np.nanmean([s[2] for s in off_scores])
    off_pause = np.nanmean([s[3] for s in off_scores])
    per_frame_off = t_off / n_frames * 1e3
    lines = [f'{n_frames} frames ({n_frames * HOP_S:.0f} s of speech) in {len(audio)} takes; '
             f'offline (peer, unbounded lag): duration KL {off_kl:.3f}, KE RMSE {off_rmse:.3f}, '
             f'intensity–log KE r {off_r:.2f}, KE pauses ÷ speech {off_pause:.2f}, '
             f'{per_frame_off:.3f} ms per frame.', '',
             '| lag [s] | prosody labels = offline | gesture labels = offline | duration KL | '
             'KE RMSE | intensity–log KE r | KE pauses ÷ speech | prosody ms (median / p99) | '
             'decode ms (median / p99) | chain ms (median / p99) | '
             'chain p99 / offline per frame | latency [s] |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f'| {r[0]:g} | {r[1]:.1%} | {r[2]:.1%} | {r[3]:.3f} | {r[4]:.3f} | '
                     f'{r[12]:.2f} | {r[13]:.2f} | '
                     f'{r[5]:.3f} / {r[6]:.3f} | {r[7]:.3f} / {r[8]:.3f} | '
                     f'{r[9]:.3f} / {r[10]:.3f} | {r[10] / per_frame_off:.1f} | {r[11]:.2f} |')
    lines += ['', paced_rows(synth, audio[0], PACED_S[0] if quick else PACED_S[1])]
    return '\n'.join(lines)


def paced_rows(synth, y, seconds: float, lag_s: float = 1.0) -> str:
    """Per-frame times of the chain fed in real time beside the tight loop, same speech."""
    y = y[:int(seconds * WORKING_SR)]
    out = [f'The first {len(y) / WORKING_SR:.0f} s of the first take at lag {lag_s:g} s, fed '
           'in real time (a chunk every 25 ms, as a microphone gives them) and in a tight '
           'loop (each chunk as soon as the last is done), ms per frame:', '',
           '| feed | prosody (median / p99) | decode (median / p99) | chain (median / p99) |',
           '|---|---|---|---|']
    for name, paced in (('real time', True), ('tight loop', False)):
        *_, p, d, a, _ = stream_take(synth, y, lag_s, paced=paced)
        cells = [f'{np.median(x) * 1e3:.3f} / {np.percentile(x, 99) * 1e3:.3f}'
                 for x in (p, d, a)]
        out.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(out + ['', floor_rows(min(len(y) // HOP_LENGTH, FLOOR_FRAMES))])


def frame_times(work, n_frames: int, *, paced: bool) -> np.ndarray:
    """Time ``work()`` once per 25 ms frame, fed in real time or in a tight loop [s]."""
    times = np.empty(n_frames)
    start = time.perf_counter()
    for i in range(n_frames):
        if paced:
            wait_for_frame(start, i)
        t0 = time.perf_counter()
        work()
        times[i] = time.perf_counter() - t0
    return times


def floor_rows(n_frames: int) -> str:
    """Return the machine's own price of real-time pace: fixed numpy work, both feeds.

    The peer of :func:`paced_rows`: the same schedule with nothing of the chain, one (and
    twenty) numpy rffts of a 400-sample frame, so that the rise from the tight loop to
    real time can be read against what this machine charges any Python process that waits
    25 ms between frames (the code and data it runs, gone cold in the wait).
    """
    frame = np.random.default_rng(0).standard_normal(HOP_LENGTH)
    out = ['The same schedule with fixed work instead of the chain (the machine\'s floor), '
           'ms per frame:', '',
           '| work per frame | real time (median / p99) | tight loop (median / p99) | '
           'real time ÷ tight, median |', '|---|---|---|---|']
    for k in (1, 20):
        def work(k=k):
            for _ in range(k):
                np.fft.rfft(frame)
        paced, tight = (frame_times(work, n_frames, paced=p) for p in (True, False))
        name = f'{k} numpy rfft{"s" if k > 1 else ""} of {HOP_LENGTH} samples'
        out.append(f'| {name} | {np.median(paced) * 1e3:.3f} / '
                   f'{np.percentile(paced, 99) * 1e3:.3f} | {np.median(tight) * 1e3:.3f} / '
                   f'{np.percentile(tight, 99) * 1e3:.3f} | '
                   f'{np.median(paced) / np.median(tight):.1f} |')
    return '\n'.join(out)


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='small input (CI smoke run)')
    parser.add_argument('--hogs', type=int, default=0, help='busy processes beside the run')
    parser.add_argument('--nice', type=int, default=0,
                        help='niceness added to this process after the hogs start')
    args = parser.parse_args()
    with cpu_hogs(args.hogs):
        niceness = set_niceness(args.nice) if args.nice else os.nice(0)
        if args.hogs:
            print(f'Beside {args.hogs} CPU hogs at niceness {niceness - args.nice}; this '
                  f'process at niceness {niceness}.\n')
        print(run(args.quick))
