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

"""Long inputs (issues 12, 22): peak RSS and time of the command line against input length.

Speech (espeak-ng, or the ZEGGS take if espeak-ng is missing) is repeated to each length
and written as a 22.05 kHz int16 WAV (espeak-ng's own format, so synthesize resamples as
for a real file); each command runs in a fresh process, whose peak RSS is read from
``wait4`` (what ``/usr/bin/time -v`` prints as "Maximum resident set size") by a small
launcher whose child it is (:mod:`child_usage`: a child's peak counts its parent's). Target: 2 h of
speech synthesized, and exported as a bag, under 1 GB each.

The offline hour (issue 22): the real ZEGGS take (espeak-ng speech without it) tiled to an
hour at 16 kHz goes through ``gesture-synth synthesize -o out.bvh`` twice in fresh
processes, with the numba cache filled by an earlier run: once plain, for the wall time
and peak RSS (target: 3 s, 500 MB), once under cProfile, whose cumulative times are split
into the parts of :data:`PARTS` (a part's time includes loading its numba kernels from the
cache; the first prosody frame loads YIN's). Beside it, in the same run, the package's
YIN (on its two threads, then on one) and Praat's pitch analysis (parselmouth
``to_pitch``, 60-500 Hz, 25 ms step: the peer of ``bench_features``) each time the same
hour, minute by minute, and their ratio.

Usage::

    .venv/bin/python benchmarks/bench_long_input.py [--quick]

``--quick`` (CI smoke run, under a minute): 1 and 5 min for synthesize, 1 min for
export-bag, the profile of 1 min; full: 5, 30 and 120 min for synthesize and for export-bag,
the profile of the hour.
"""

import argparse
import os
import pathlib
import pstats
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import soundfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from child_usage import run_measured  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
ZEGGS_WAV = ROOT.parent / 'shared' / 'data' / 'zeggs' / '067_Speech_2_x_1_0.wav'
TEXT = ('The quick brown fox jumps over the lazy dog. Yesterday I went to the market and '
        'bought some apples, but honestly, they were not very good. Would you like to come '
        'with me tomorrow? We could take the train and see the old castle by the river.')
#: Rate of the long WAV files [Hz].
RATE = 22050
#: Peak RSS that 2 h of synthesize or export-bag must stay under [MB] (issue 12).
TARGET_MB = 1000
#: The offline hour's targets (issue 22): wall time [s] and peak RSS [MB].
HOUR_TARGET_S, HOUR_TARGET_MB = 3.0, 500
#: Rate of the hour's WAV [Hz]: the working rate, so that nothing is resampled.
HOUR_RATE = 16000
#: Parts of the profiled synthesize: name, then the (file, function) pairs whose cumulative
#: times make it; a leading '-' subtracts a pair (a part nested inside another one).
PARTS = [
    ('read the WAV', [('audio/io.py', '_file_blocks')]),
    ('YIN pitch', [('audio/pitch.py', 'yin')]),
    ('other prosody features (eq. 1-4)', [('audio/prosody.py', 'extract_frames'),
                                          ('-audio/pitch.py', 'yin')]),
    ('rhythm envelope (band-pass, rectify, low-pass; eq. 8)', [('audio/rhythm.py', 'push')]),
    ('prosody labels (branch HMM, eq. 5)', [('model/clustering.py', 'predict_states')]),
    ('HSMM Viterbi (eq. 17)', [('model/hsmm.py', 'decode')]),
    ('unit selection (eq. 18-21)', [('synthesis/unit_selection.py', 'select_units')]),
    ('animation: warp, blend, slew limit', [('synthesis/animation.py', 'append')]),
    ('beat alignment (warp to the beats)', [('synthesis/beat_alignment.py', 'align_strokes')]),
    ('rest in pauses (gate, hold filter)', [('synthesis/synthesizer.py', 'rest_in_pauses_of')]),
    ('BVH text', [('outputs/files.py', 'write_bvh_file')]),
]


def speech(folder: pathlib.Path) -> np.ndarray:
    """Return a few sentences of speech as int16 at RATE."""
    exe = shutil.which('espeak-ng')
    if exe:
        path = folder / 'base.wav'
        subprocess.run([exe, '-w', str(path), TEXT], check=True, capture_output=True)
        y, sr = soundfile.read(str(path), dtype='int16')
    elif ZEGGS_WAV.exists():
        y, sr = soundfile.read(str(ZEGGS_WAV), dtype='int16')
    else:
        raise RuntimeError('need espeak-ng or the ZEGGS take for speech')
    if sr != RATE:
        from gesture_synth.audio.io import resample
        y = np.rint(resample(y / 32768.0, sr, RATE) * 32767).astype(np.int16)
    return y.reshape(len(y), -1)[:, 0]


def long_wav(base: np.ndarray, minutes: float, path: pathlib.Path) -> pathlib.Path:
    """Write base repeated to minutes of audio as path, block by block (no 2 h array)."""
    n = int(minutes * 60 * RATE)
    with soundfile.SoundFile(str(path), 'w', RATE, 1, 'PCM_16') as f:
        written = 0
        while written < n:
            part = base[:n - written]
            f.write(part)
            written += len(part)
    return path


def measure(args: list) -> tuple[float, float]:
    """Run the CLI with args in a fresh process; return (peak RSS [MB], wall time [s])."""
    exe = pathlib.Path(sys.executable).with_name('gesture-synth')
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'gesture_synth.cli']
    rss, wall, _, code, err = run_measured(cmd + args)
    if code:
        raise RuntimeError(f'{" ".join(args[:1])} failed: {err[-500:]}')
    return rss, wall


def length_table(quick: bool) -> str:
    """Return the Markdown table of peak RSS and time against input length."""
    plan = ([('synthesize', 1), ('synthesize', 5), ('export-bag', 1)] if quick else
            [('synthesize', 5), ('synthesize', 30), ('synthesize', 120),
             ('export-bag', 5), ('export-bag', 30), ('export-bag', 120)])
    rows = ['| command | speech [min] | peak RSS [MB] | time [s] | growth [MB per h of speech] |',
            '|---|---|---|---|---|']
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        base = speech(folder)
        first = {}
        for command, minutes in plan:
            wav = long_wav(base, minutes, folder / f'speech_{minutes}.wav')
            out = folder / ('out.bvh' if command == 'synthesize' else f'bag_{minutes}')
            rss, elapsed = measure([command, str(wav), '-o', str(out)])
            first.setdefault(command, (minutes, rss))
            m0, r0 = first[command]
            slope = f'{(rss - r0) / (minutes - m0) * 60:.0f}' if minutes > m0 else ''
            rows.append(f'| {command} | {minutes:g} | {rss:.0f} | {elapsed:.1f} | {slope} |')
            wav.unlink()
            if out.is_dir():
                shutil.rmtree(out)
            else:
                out.unlink()
    rows.append(f'\nTarget: 120 min of synthesize and of export-bag under {TARGET_MB} MB '
                'peak RSS.')
    return '\n'.join(rows)


def hour_speech(folder: pathlib.Path) -> tuple[np.ndarray, str]:
    """Return (speech as int16 at HOUR_RATE, what it is): the ZEGGS take, else espeak-ng."""
    if ZEGGS_WAV.exists():
        y, sr = soundfile.read(str(ZEGGS_WAV), dtype='int16')
        what = 'the ZEGGS take'
    else:
        y, sr = speech(folder), RATE
        what = 'espeak-ng speech'
    y = y.reshape(len(y), -1)[:, 0]
    if sr != HOUR_RATE:
        from gesture_synth.audio.io import resample
        y = np.rint(resample(y / 32768.0, sr, HOUR_RATE) * 32767).astype(np.int16)
    return y, what


def profile_parts(path: pathlib.Path) -> tuple[float, list]:
    """Return (total [s], [(part, seconds)] + the rest) of a cProfile file of synthesize."""
    stats = pstats.Stats(str(path)).stats
    total = max(ct for _, _, _, ct, _ in stats.values())

    def cumulative(file: str, func: str) -> float:
        return sum(v[3] for (f, _, name), v in stats.items()
                   if name == func and f.replace(os.sep, '/').endswith('gesture_synth/' + file))

    command = cumulative('commands.py', 'cmd_synthesize')
    parts = [('start-up: imports, numba cache, argument parsing', total - command),
             ('model file', cumulative('synthesis/synthesizer.py', 'load'))]
    for name, pairs in PARTS:
        signed = [(-1.0, f[1:], g) if f.startswith('-') else (1.0, f, g) for f, g in pairs]
        parts.append((name, sum(sign * cumulative(f, g) for sign, f, g in signed)))
    parts.append(('the rest', total - sum(t for _, t in parts)))
    return total, parts


def pitch_times(wav: pathlib.Path) -> tuple[float, float, float]:
    """Return the seconds of (the package's YIN, the same on one thread, Praat's to_pitch).

    Over wav, minute by minute: a minute is 2399 frames, which YIN splits over two
    threads (``pitch.SPLIT_FRAMES``); the second time it runs them all on this one.
    """
    import parselmouth
    from gesture_synth.audio import pitch

    def praat_pitch(block):
        return parselmouth.Sound(block, HOUR_RATE).to_pitch(
            time_step=0.025, pitch_floor=60.0, pitch_ceiling=500.0)

    def ours(block, split: int) -> float:
        saved, pitch.SPLIT_FRAMES = pitch.SPLIT_FRAMES, split
        try:
            start = time.perf_counter()
            pitch.yin(block, sr=HOUR_RATE)
            return time.perf_counter() - start
        finally:
            pitch.SPLIT_FRAMES = saved

    two = one = praat = 0.0
    with soundfile.SoundFile(str(wav)) as f:
        for i, block in enumerate(f.blocks(blocksize=60 * HOUR_RATE, dtype='float64')):
            if i == 0:                  # loads the numba kernels: not the analysis's time
                pitch.yin(block[:HOUR_RATE], sr=HOUR_RATE)
                pitch.yin(block, sr=HOUR_RATE)         # and starts the helper thread
                praat_pitch(block[:HOUR_RATE])
            two += ours(block, pitch.SPLIT_FRAMES)
            one += ours(block, 1 << 62)
            start = time.perf_counter()
            praat_pitch(block)
            praat += time.perf_counter() - start
    return two, one, praat


def hour_table(minutes: float, *, warm: bool = True) -> str:
    """Return the profile of synthesize on ``minutes`` of speech, its wall time and peak RSS.

    ``warm``: first fill the numba cache with a short run (needless after another
    synthesize of this package, as :func:`length_table`'s).
    """
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        base, what = hour_speech(folder)
        wav = folder / 'hour.wav'
        n = int(minutes * 60 * HOUR_RATE)
        soundfile.write(str(wav), np.resize(base, n), HOUR_RATE, 'PCM_16')
        if warm:                            # fills the numba cache (compiles are not timed)
            short = folder / 'warm.wav'
            soundfile.write(str(short), base[:10 * HOUR_RATE], HOUR_RATE, 'PCM_16')
            measure(['synthesize', str(short), '-o', str(folder / 'warm.bvh')])
        rss, wall = measure(['synthesize', str(wav), '-o', str(folder / 'out.bvh')])
        prof = folder / 'synthesize.prof'
        subprocess.run([sys.executable, '-m', 'cProfile', '-o', str(prof), '-m',
                        'gesture_synth.cli', 'synthesize', str(wav), '-o',
                        str(folder / 'profiled.bvh')], check=True, stdout=subprocess.DEVNULL)
        total, parts = profile_parts(prof)
        try:
            ours, one_thread, praat = pitch_times(wav)
        except ImportError:
            ours = one_thread = praat = float('nan')
    rows = [f'synthesize -o out.bvh on {minutes:g} min of {what} at {HOUR_RATE} Hz: '
            f'wall {wall:.1f} s, peak RSS {rss:.0f} MB (targets for the hour: '
            f'{HOUR_TARGET_S:g} s, {HOUR_TARGET_MB} MB; warm numba cache)', '',
            f'| part (cProfile, total {total:.1f} s) | time [s] | share |', '|---|---:|---:|']
    rows += [f'| {name} | {t:.2f} | {t / total:.0%} |' for name, t in parts]
    rows += ['', '| pitch of the same speech, minute by minute | time [s] | × real time |',
             '|---|---:|---:|']
    for name, t in (('gesture_synth YIN (audio.pitch.yin), two threads', ours),
                    ('gesture_synth YIN on one thread', one_thread),
                    ('Praat to_pitch (parselmouth), 60-500 Hz, 25 ms', praat)):
        rows.append(f'| {name} | {t:.2f} | {minutes * 60 / t:,.0f} |')
    rows.append(f'\nRatio YIN / Praat: {ours / praat:.2f} (below 1: ours is faster).')
    return '\n'.join(rows)


def run(quick: bool) -> str:
    """Return the Markdown tables: RSS and time against length, and the profile of the hour."""
    return length_table(quick) + '\n\n' + hour_table(1 if quick else 60, warm=False)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='1-5 min of speech, a 1 min profile: CI smoke run')
    args = parser.parse_args(argv)
    print(run(args.quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
