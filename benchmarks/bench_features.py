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

"""Benchmark: speed of the prosody feature vector (eq. 1-4) against pitch trackers.

Runs on the real ZEGGS take when it is present (read at run time only), else on a 60 s
espeak-ng recording. Every row analyses the same 25 ms / 50 ms frames; numba is warmed up
before timing and each row is the best of a few repeats.

A second table scores the voicing of our tracker and of librosa.pyin against Praat
(parselmouth ``to_pitch``, 60-500 Hz, 25 ms step) on ~10 s clips, each cut to whole frames
so that Praat's frame centres fall on ours: the voicing-decision error (frames where
voiced/unvoiced differ) and the gross pitch error (jointly voiced frames off by > 20 %),
and our voicing error with the clip scaled to 0.25× and 0.1× (Praat at the same gain):
the silence level follows the input's running peak, so it should not change.

    .venv/bin/python benchmarks/bench_features.py [--quick]
"""

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from gesture_synth.audio.io import load_audio
from gesture_synth.audio.pitch import yin
from gesture_synth.audio.prosody import extract_frames, prosody_features
from gesture_synth.audio.rhythm import rhythm_envelope
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, WORKING_SR

REPO = pathlib.Path(__file__).resolve().parents[1]
ZEGGS_WAV = pathlib.Path(os.environ.get('GESTURE_SYNTH_ZEGGS', REPO.parent / 'shared' / 'data'
                                        / 'zeggs')) / '067_Speech_2_x_1_0.wav'
TEXT = ('When a robot talks with its hands, each beat of the arm lands on a stressed '
        'syllable, and the listener follows the rhythm of the sentence more easily. ')


def speech() -> tuple[np.ndarray, str]:
    """Return the benchmark audio at WORKING_SR and a description of it."""
    if ZEGGS_WAV.exists():
        y, _ = load_audio(ZEGGS_WAV)
        return y, f'ZEGGS take ({len(y) / WORKING_SR:.0f} s)'
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / 'speech.wav'
        subprocess.run([shutil.which('espeak-ng') or 'espeak-ng', '-w', str(path), TEXT * 8],
                       check=True, capture_output=True)
        y, _ = load_audio(path)
    y = np.resize(y, 60 * WORKING_SR)
    return y, 'espeak-ng speech (60 s)'


def best_times(rows, repeats: int) -> list[float]:
    """Return each row's fastest call [s], after a warm-up call of every row.

    Rows are timed round-robin, so that load from other processes on a shared machine
    falls on every row alike; pyin (slow) runs once.
    """
    best = [np.inf] * len(rows)
    for name, x, fn, _ in rows:
        if 'pyin' not in name:
            fn(x)
    for r in range(repeats):
        for i, (name, x, fn, _) in enumerate(rows):
            if 'pyin' in name and r > 0:
                continue
            t0 = time.perf_counter()
            fn(x)
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def candidates(y: np.ndarray, quick: bool) -> list[tuple[str, np.ndarray, object, bool]]:
    """Return (name, audio, callable, is_ours) rows to time."""
    rows = [
        ('gesture_synth eq. 4 features (YIN + I + c + norm + Δ)', y,
         lambda x: prosody_features(extract_frames(x)), True),
        ('gesture_synth YIN pitch alone', y, lambda x: yin(x), True),
        ('gesture_synth rhythm envelope (eq. 8 input)', y, lambda x: rhythm_envelope(x), True),
    ]
    try:
        import librosa
        rows.append(('librosa.yin', y, lambda x: librosa.yin(
            x, fmin=60.0, fmax=500.0, sr=WORKING_SR, frame_length=FRAME_LENGTH,
            hop_length=HOP_LENGTH, center=False), False))
        short = y[:10 * WORKING_SR] if quick else y
        rows.append((f'librosa.pyin ({len(short) / WORKING_SR:.0f} s)', short,
                     lambda x: librosa.pyin(x, fmin=60.0, fmax=500.0, sr=WORKING_SR,
                                            frame_length=FRAME_LENGTH,
                                            hop_length=HOP_LENGTH, center=False), False))
    except ImportError:
        pass
    try:
        import parselmouth
        rows.append(('Praat to_pitch (parselmouth)', y, lambda x: parselmouth.Sound(
            x.astype(np.float64), WORKING_SR).to_pitch(
                time_step=0.025, pitch_floor=60.0, pitch_ceiling=500.0), False))
    except ImportError:
        pass
    return rows


def run(quick: bool) -> str:
    """Time every row and return a Markdown table with ratios to the best peer."""
    y, what = speech()
    if quick:
        y = y[:20 * WORKING_SR]
        what += ', first 20 s'
    repeats = 3 if quick else 7
    rows = candidates(y, quick)
    results = []
    for (name, x, _, ours), seconds in zip(rows, best_times(rows, repeats)):
        n_frames = 1 + (len(x) - FRAME_LENGTH) // HOP_LENGTH
        results.append((name, n_frames / seconds, len(x) / WORKING_SR / seconds, ours))
    best_peer = max((r[2] for r in results if not r[3]), default=float('nan'))
    lines = [f'Prosody features on {what}, {len(y) / WORKING_SR:.0f} s, '
             f'best of {repeats} (pyin: 1)', '',
             '| method | frames/s | × real time | ratio to best peer |',
             '| --- | ---: | ---: | ---: |']
    for name, fps, rt, _ in results:
        lines.append(f'| {name} | {fps:,.0f} | {rt:,.0f} | {rt / best_peer:.2f} |')
    return '\n'.join(lines)


def on_praat_grid(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (y cut to whole frames plus one sample, Praat's f0 per frame, 0 = unvoiced)."""
    import parselmouth
    n = 1 + (len(y) - 1 - FRAME_LENGTH) // HOP_LENGTH
    y = np.asarray(y[:FRAME_LENGTH + (n - 1) * HOP_LENGTH + 1], dtype=np.float64)
    pitch = parselmouth.Sound(y, WORKING_SR).to_pitch(
        time_step=HOP_LENGTH / WORKING_SR, pitch_floor=60.0, pitch_ceiling=500.0)
    return y, pitch.selected_array['frequency']


def voicing_scores(f0: np.ndarray, voiced: np.ndarray, praat_f0: np.ndarray):
    """Return (voicing-decision error, gross pitch error) against Praat's f0."""
    praat_voiced = praat_f0 > 0
    both = voiced & praat_voiced
    gross = np.mean(np.abs(f0[both] / praat_f0[both] - 1) > 0.2) if both.any() else np.nan
    return np.mean(voiced != praat_voiced), gross


def voicing(y: np.ndarray, clip_s: float = 10.0) -> str:
    """Score ours and librosa.pyin against Praat per clip; return a Markdown table."""
    try:
        import librosa
        import parselmouth  # noqa: F401
    except ImportError:
        return 'voicing: needs librosa and praat-parselmouth'
    n_clips = max(1, round(len(y) / (clip_s * WORKING_SR)))
    edges = np.linspace(0, len(y), n_clips + 1).astype(int)
    gains = (0.25, 0.1)
    lines = ['| clip | Praat voiced | ours: voicing error | ours: GPE | pyin: voicing error '
             '| pyin: GPE | ' + ' | '.join(f'ours at {g}×: error / GPE' for g in gains)
             + ' |', '| --- | ---: | ---: | ---: | ---: | ---: |' + ' ---: |' * len(gains)]
    for a, b in zip(edges[:-1], edges[1:]):
        clip, praat_f0 = on_praat_grid(y[a:b])
        track = yin(clip)
        p_f0, p_voiced, _ = librosa.pyin(clip, fmin=60.0, fmax=500.0, sr=WORKING_SR,
                                         frame_length=FRAME_LENGTH, hop_length=HOP_LENGTH,
                                         center=False)
        ours = voicing_scores(track.f0_hz, track.voiced, praat_f0)
        peer = voicing_scores(np.nan_to_num(p_f0), p_voiced, praat_f0)
        scaled = []
        for gain in gains:
            quiet, quiet_f0 = on_praat_grid(gain * y[a:b])
            track = yin(quiet)
            scaled.append(voicing_scores(track.f0_hz, track.voiced, quiet_f0))
        lines.append(f'| {a / WORKING_SR:.0f}-{b / WORKING_SR:.0f} s | '
                     f'{np.mean(praat_f0 > 0):.0%} | {ours[0]:.1%} | {ours[1]:.1%} | '
                     f'{peer[0]:.1%} | {peer[1]:.1%} | '
                     + ' | '.join(f'{e:.1%} / {g:.1%}' for e, g in scaled) + ' |')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the benchmark table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='20 s of audio, CI smoke run')
    quick = parser.parse_args(argv).quick
    print(run(quick))
    y, what = speech()
    y = y[:20 * WORKING_SR] if quick else y
    print(f'\nVoicing against Praat on {what}, {len(y) / WORKING_SR:.0f} s in ~10 s clips\n')
    print(voicing(y))
    return 0


if __name__ == '__main__':
    sys.exit(main())
