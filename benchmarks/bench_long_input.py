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

"""Long inputs (issue 12): peak RSS and time of the command line against input length.

Speech (espeak-ng, or the ZEGGS take if espeak-ng is missing) is repeated to each length
and written as a 22.05 kHz int16 WAV (espeak-ng's own format, so synthesize resamples as
for a real file); each command runs in a fresh process, whose peak RSS is read from
``wait4`` (what ``/usr/bin/time -v`` prints as "Maximum resident set size"). Target: 2 h of
speech synthesized, and exported as a bag, under 1 GB each.

Usage::

    .venv/bin/python benchmarks/bench_long_input.py [--quick]

``--quick`` (CI smoke run, under a minute): 1 and 5 min for synthesize, 1 min for
export-bag; full: 5, 30 and 120 min for synthesize and for export-bag.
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
import soundfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
ZEGGS_WAV = ROOT.parent / 'shared' / 'data' / 'zeggs' / '067_Speech_2_x_1_0.wav'
TEXT = ('The quick brown fox jumps over the lazy dog. Yesterday I went to the market and '
        'bought some apples, but honestly, they were not very good. Would you like to come '
        'with me tomorrow? We could take the train and see the old castle by the river.')
#: Rate of the long WAV files [Hz].
RATE = 22050
#: Peak RSS that 2 h of synthesize or export-bag must stay under [MB] (issue 12).
TARGET_MB = 1000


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
    start = time.perf_counter()
    proc = subprocess.Popen(cmd + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    elapsed = time.perf_counter() - start
    if proc.returncode:
        raise RuntimeError(f'{" ".join(args[:1])} failed: {err.decode()[-500:]}')
    return usage.ru_maxrss / 1024.0, elapsed


def run(quick: bool) -> str:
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


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='1-5 min of speech, CI smoke run')
    args = parser.parse_args(argv)
    print(run(args.quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
