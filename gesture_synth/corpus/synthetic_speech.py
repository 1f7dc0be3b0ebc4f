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

"""The synthetic speaker's speech: espeak-ng clauses fitted to the gesture phrases.

A run of gesture phrases between two rests is one sentence, spoken phrase by phrase (one
clause each, with the class's loudness, pitch and rate of ``CLASS_STYLE``, so that prosody
is informative about the gesture class), the clauses joined by gaps under 0.1 s; rest
phrases are pauses. The energy peaks of each clause (prosodic peaks) are where beats may
land. Every espeak-ng option is set explicitly, so the same seed speaks the same samples.
"""

import shutil
import subprocess

import numpy as np
from scipy import signal

from gesture_synth.corpus.gesture_process import CLASS_STYLE
from gesture_synth.errors import AudioError
from gesture_synth.timing import WORKING_SR

#: A sentence starts ONSET_S after its first phrase starts and ends TAIL_S before its last
#: phrase ends [s] (uniform ranges): a rest of 0.5 s is a pause of 0.55 s at least.
ONSET_S, TAIL_S = (0.02, 0.12), (0.05, 0.2)


VOICES = ('en-us', 'en-gb', 'en-gb-x-rp', 'en-gb-scotland', 'en-029')


_SUBJECTS = ('the robot', 'my friend', 'the teacher', 'our little team', 'this idea',
             'the old man', 'a small child', 'the city council', 'everyone here', 'the music',
             'my grandmother', 'the river', 'a clever student', 'the evening news')
_VERBS = ('builds', 'remembers', 'carries', 'explains', 'follows', 'imagines', 'changes',
          'discovers', 'watches', 'answers', 'paints', 'describes', 'reaches', 'forgets')
_OBJECTS = ('a bright red balloon', 'the long story', 'every little detail', 'the garden',
            'a new direction', 'the morning train', 'two heavy boxes', 'the whole picture',
            'a simple question', 'the mountain road', 'our favourite song', 'the last page')
_TAILS = ('very slowly', 'in the evening', 'without any doubt', 'again and again',
          'near the river', 'before the winter', 'with great care', 'right now', 'at last',
          'for a moment', 'all day long', 'on a Sunday')
_LINKS = ('and then', 'but', 'because', 'so', 'although', 'while', 'and')


def speak_utterance(exe: str, rng, spans: list) -> tuple:
    """Speak one utterance whose phrases are ``spans``: one clause per gesture phrase.

    Returns
    -------
    audio : np.ndarray
        Float samples at WORKING_SR (int16 scale) over the spans, on a faint noise floor
        (never digital silence).
    clauses : list of (start [s], end [s])
        Where each clause is spoken.
    peaks : list of (span index, time [s])
        The prosodic peaks of each clause: the candidates for beats.
    """
    n_samples = int(round(spans[-1].end_s * WORKING_SR))
    audio = rng.normal(0.0, 2.0, n_samples)  # a faint noise floor, never digital silence
    voice = VOICES[int(rng.integers(len(VOICES)))]
    base_rate = float(rng.uniform(140, 185))
    base_pitch = float(rng.uniform(35, 65))
    clauses, candidates = [], []
    for run in _sentences(spans):
        for j, k in enumerate(run):
            span, style = spans[k], CLASS_STYLE[spans[k].label]
            first, last = j == 0, j == len(run) - 1
            onset = float(rng.uniform(*ONSET_S) if first else rng.uniform(0.0, 0.03))
            tail = float(rng.uniform(*TAIL_S) if last else rng.uniform(0.02, 0.05))
            avail = (span.end_s - span.start_s) - onset - tail
            if avail < 0.25:
                continue
            rate = base_rate * style['rate'] * float(rng.uniform(0.95, 1.05))
            pitch = int(np.clip(round(base_pitch + style['pitch'] + rng.uniform(-4, 4)), 0, 99))
            n_words = max(1, int(round(avail * rate / 60.0 * 0.9)))
            speech = _speak_fit(exe, _clause(rng, n_words, first=first, last=last), avail,
                                voice=voice, rate=rate, pitch=pitch,
                                amplitude=style['amplitude'])
            t0 = span.start_s + onset
            i0 = int(round(t0 * WORKING_SR))
            audio[i0:i0 + len(speech)] += speech
            clauses.append((t0, t0 + len(speech) / WORKING_SR))
            candidates += [(k, t0 + p) for p in _prosodic_peaks(speech)]
    return audio, clauses, candidates


def _sentences(spans: list) -> list:
    """Return the runs of consecutive gesture (non-rest) span indices: one sentence each."""
    runs, cur = [], []
    for k, s in enumerate(spans):
        if s.label == 'rest':
            if cur:
                runs.append(cur)
            cur = []
        else:
            cur.append(k)
    return runs + ([cur] if cur else [])


def _clause(rng, n_words: int, *, first: bool, last: bool) -> str:
    text = _sentence(rng, n_words)[:-1]
    if not first:
        text = text[0].lower() + text[1:]
    return text + ('.' if last else ',')


def _sentence(rng, n_words: int) -> str:
    words = []
    while len(words) < n_words:
        if words:
            words += str(rng.choice(_LINKS)).split()
        clause = [rng.choice(_SUBJECTS), rng.choice(_VERBS), rng.choice(_OBJECTS)]
        if rng.random() < 0.5:
            clause.append(rng.choice(_TAILS))
        words += ' '.join(map(str, clause)).split()
    return ' '.join(words[:n_words]).capitalize() + '.'


def espeak_exe() -> str:
    """Return the espeak-ng executable, or raise AudioError saying how to install it."""
    exe = shutil.which('espeak-ng')
    if exe is None:
        raise AudioError('espeak-ng is not installed, and the synthetic corpus speaks with '
                         'it: install it (Debian/Ubuntu: `sudo apt-get install espeak-ng`; '
                         'macOS: `brew install espeak-ng`) and try again.')
    return exe


def _espeak(exe: str, text: str, *, voice: str, rate: float, pitch: int,
            amplitude: int) -> np.ndarray:
    """Speak text; return float samples at WORKING_SR (int16 scale), silences trimmed."""
    cmd = [exe, '-v', voice, '-s', str(int(round(rate))), '-p', str(pitch), '-a',
           str(int(amplitude)), '-g', '0', '-k', '0', '--stdout', text]
    try:
        res = subprocess.run(cmd, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as err:
        msg = getattr(err, 'stderr', b'') or b''
        raise AudioError(f'espeak-ng failed ({" ".join(cmd[:-1])}): '
                         f'{msg.decode(errors="replace").strip() or err}.') from err
    raw = res.stdout
    if len(raw) < 44 or raw[:4] != b'RIFF' or raw[36:40] != b'data':
        raise AudioError('espeak-ng did not write a WAV stream to --stdout.')
    sr = int.from_bytes(raw[24:28], 'little')
    x = np.frombuffer(raw[44:44 + (len(raw) - 44) // 2 * 2], dtype='<i2').astype(float)
    loud = np.flatnonzero(np.abs(x) > 200)
    if len(loud) == 0:
        return np.zeros(0)
    x = x[max(loud[0] - 40, 0):loud[-1] + 40]
    if sr != WORKING_SR:
        g = np.gcd(WORKING_SR, sr)
        x = signal.resample_poly(x, WORKING_SR // g, sr // g)
    return x


def _speak_fit(exe: str, text: str, avail_s: float, *, voice, rate, pitch,
               amplitude) -> np.ndarray:
    """Speak text so that it lasts at most avail_s: re-speak faster once, then cut."""
    x = _espeak(exe, text, voice=voice, rate=rate, pitch=pitch, amplitude=amplitude)
    n_max = int(avail_s * WORKING_SR)
    if len(x) > n_max:
        faster = min(rate * len(x) / n_max * 1.05, 450.0)
        x = _espeak(exe, text, voice=voice, rate=faster, pitch=pitch, amplitude=amplitude)
    if len(x) > n_max:
        x = x[:n_max].copy()
        fade = min(480, n_max)
        x[n_max - fade:] *= np.linspace(1.0, 0.0, fade)
    return x


def _prosodic_peaks(x: np.ndarray) -> np.ndarray:
    """Return the times [s] of the energy peaks of speech x (syllable nuclei: beats land there)."""
    hop, win = WORKING_SR // 100, WORKING_SR // 40
    if len(x) < win:
        return np.zeros(0)
    frames = np.lib.stride_tricks.sliding_window_view(x, win)[::hop]
    db = 10 * np.log10(np.mean(frames ** 2, axis=1) + 1e-3)
    db = np.convolve(db, np.ones(5) / 5, mode='same')
    peaks, _ = signal.find_peaks(db, height=db.max() - 15, prominence=4, distance=25)
    return (peaks * hop + win / 2) / WORKING_SR
