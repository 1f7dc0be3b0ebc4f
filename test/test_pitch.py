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

"""YIN against a pure tone, a loop-based eq. 2/3, librosa's yin, and Praat's voicing."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from conftest import espeak, require
from gesture_synth.audio.io import load_audio
from gesture_synth.errors import ParameterError
from gesture_synth.audio.pitch import (PEAK_FLOOR, SILENCE_THRESHOLD, difference_function,
                                       hann_window, lag_range, yin)
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, prosody_frame_times

SR = 16000
#: Agreement with Praat that the voicing must reach on every clip (issue 10).
MAX_VOICING_ERROR = 0.12
MAX_GROSS_ERROR = 0.05


def harmonic(f0, seconds=1.0, n_harmonics=5, sr=SR):
    """Return a harmonic complex with 1/h amplitudes [shape=(seconds·sr,)]."""
    t = np.arange(int(seconds * sr)) / sr
    return sum(np.sin(2 * np.pi * f0 * h * t) / h for h in range(1, n_harmonics + 1)) / 3


@pytest.mark.parametrize('f0', [100.0, 220.0, 137.5])
@pytest.mark.parametrize('n_harmonics', [1, 6])
def test_known_f0_within_one_percent(f0, n_harmonics):
    track = yin(harmonic(f0, n_harmonics=n_harmonics))
    assert track.voiced.all()
    assert_allclose(track.f0_hz, f0, rtol=0.01)
    assert (track.confidence > 0.9).all()


def loop_difference(x, tau, win):
    """Eq. 2 straight from its definition for one frame x."""
    return sum((x[j] - x[j + tau]) ** 2 for j in range(win))


@pytest.mark.parametrize('frame_length,hop,win', [(800, 400, 400), (600, 250, 320)])
def test_difference_function_matches_loop(rng, frame_length, hop, win):
    y = rng.standard_normal(frame_length + 3 * hop) + harmonic(180.0, 0.2)[:frame_length + 3 * hop]
    tau_max = 150
    got = difference_function(y, 4, tau_max=tau_max, frame_length=frame_length,
                              hop_length=hop, win_length=win)
    for k in range(4):
        x = y[k * hop:k * hop + frame_length]
        want = [loop_difference(x, tau, win) for tau in range(tau_max + 1)]
        assert_allclose(got[k], want, rtol=1e-9, atol=1e-9)


def test_confidence_is_eq3_by_loop(rng):
    y = harmonic(160.0, 0.3) + 0.05 * rng.standard_normal(int(0.3 * SR))
    track = yin(y)
    tau_min, tau_max = lag_range(SR, 60.0, 500.0)
    for k in (0, 3, 7):
        x = y[k * 400:k * 400 + 800]
        e = [loop_difference(x, i, 400) for i in range(tau_max + 1)]
        tau = int(track.lag[k])
        assert tau_min <= tau <= tau_max
        want = 1 - e[tau] / (sum(e[1:tau + 1]) / tau)
        assert_allclose(track.confidence[k], want, rtol=1e-9)
        assert_allclose(SR / tau, 160.0, rtol=0.02)


def test_silence_is_unvoiced():
    track = yin(np.zeros(SR))
    assert not track.voiced.any()
    assert_allclose(track.f0_hz, 0.0)
    assert_allclose(track.confidence, 0.0)


def test_noise_is_mostly_unvoiced(rng):
    assert yin(rng.standard_normal(SR)).voiced.mean() < 0.1


def test_frame_count_without_padding():
    assert len(yin(np.zeros(799)).f0_hz) == 0
    assert len(yin(np.zeros(800)).f0_hz) == 1
    assert len(yin(np.zeros(1199)).f0_hz) == 1
    assert len(yin(np.zeros(1200)).f0_hz) == 2


@pytest.mark.parametrize('kwargs,match', [
    ({'fmin': 20.0}, 'fmin >= 40'),
    ({'fmin': 300.0, 'fmax': 200.0}, 'fmin < fmax'),
    ({'threshold': 1.5}, 'threshold'),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        yin(np.zeros(SR), **kwargs)


@pytest.mark.slow
def test_against_librosa_and_praat_on_real_speech(zeggs):
    librosa = require('librosa', 'pip install -e ".[dev]"')
    parselmouth = require('parselmouth', 'pip install -e ".[dev]"')
    y, sr = load_audio(zeggs['wav'])
    ours = yin(y, sr=sr, fmin=60.0, fmax=500.0)
    times = prosody_frame_times(len(ours.f0_hz))
    ref = librosa.yin(y, fmin=60.0, fmax=500.0, sr=sr, frame_length=800, hop_length=400,
                      center=False)
    assert len(ref) == len(ours.f0_hz)
    pitch = parselmouth.Sound(y.astype(np.float64), sr).to_pitch(
        time_step=0.025, pitch_floor=60.0, pitch_ceiling=500.0)
    praat_t, praat_f0 = pitch.xs(), pitch.selected_array['frequency']
    idx = np.clip(np.rint((times - praat_t[0]) / 0.025).astype(int), 0, len(praat_t) - 1)
    aligned = np.abs(praat_t[idx] - times) <= 0.0125
    praat = np.where(aligned, praat_f0[idx], 0.0)
    voiced = ours.voiced & (praat > 0) & (ref > 0)
    assert voiced.sum() > 300
    for other in (ref, praat):
        gross = np.abs(ours.f0_hz[voiced] / other[voiced] - 1) > 0.2
        assert gross.mean() < 0.05


def praat_on_our_grid(y, sr=SR, fmin=60.0, fmax=500.0):
    """Return (y cut to whole frames, Praat's f0 on our frames [Hz], 0 where unvoiced).

    Praat centres its frames in the sound; cutting y to ``window + (n − 1)·hop + 1``
    samples puts Praat's frame centres on ours (the samples cut belong to no frame).
    """
    parselmouth = require('parselmouth', 'pip install -e ".[dev]"')
    n = 1 + (len(y) - 1 - FRAME_LENGTH) // HOP_LENGTH
    y = np.asarray(y[:FRAME_LENGTH + (n - 1) * HOP_LENGTH + 1], dtype=np.float64)
    pitch = parselmouth.Sound(y, sr).to_pitch(time_step=HOP_LENGTH / sr, pitch_floor=fmin,
                                              pitch_ceiling=fmax)
    assert_allclose(pitch.xs(), prosody_frame_times(n), atol=1e-4)
    return y, pitch.selected_array['frequency']


def voicing_scores(track, praat_f0):
    """Return (voicing-decision error, gross pitch error) of track against Praat."""
    praat_voiced = praat_f0 > 0
    error = np.mean(track.voiced != praat_voiced)
    both = track.voiced & praat_voiced
    gross = np.mean(np.abs(track.f0_hz[both] / praat_f0[both] - 1) > 0.2)
    return error, gross


def boersma_strength(x, window):
    """Return s(τ) = r_xw(τ) / (r_xw(0) r_w(τ)) of one frame, straight from its definition."""
    xw = (x - x.mean()) * window
    n = len(x)
    return np.array([np.dot(xw[:n - tau], xw[tau:]) / np.dot(xw, xw)
                     / (np.dot(window[:n - tau], window[tau:]) / np.dot(window, window))
                     for tau in range(n // 2)])


def climb(s, tau, lo, hi):
    """Return the local maximum of s reached by climbing from tau within [lo, hi]."""
    while True:
        if tau < hi and s[tau + 1] > s[tau]:
            tau += 1
        elif tau > lo and s[tau - 1] > s[tau]:
            tau -= 1
        else:
            return tau


def test_strength_is_boersmas_autocorrelation(rng):
    y = harmonic(180.0, 0.3) * np.linspace(0.2, 1.0, int(0.3 * SR))
    y += 0.05 * rng.standard_normal(len(y))
    track = yin(y)
    window, _ = hann_window(800)
    tau_min, tau_max = lag_range(SR, 60.0, 500.0)
    for k in range(len(track.lag)):
        s = boersma_strength(y[k * 400:k * 400 + 800], window)
        peak = s[climb(s, int(track.lag[k]), tau_min, tau_max)]
        assert peak <= track.strength[k] <= peak + 0.01   # parabolic refinement adds a bit
        assert track.voiced[k]
        if track.confidence[k] > 0.9:                     # YIN's own dip: the period itself
            assert_allclose(track.f0_hz[k], 180.0, rtol=0.01)


def test_voicing_needs_periodicity_and_level(rng):
    tone = harmonic(150.0)
    assert yin(tone).voiced.all() and (yin(tone).strength > 0.95).all()
    noisy = tone + 0.15 * rng.standard_normal(SR)   # about 6 dB SNR: voiced to Praat
    assert yin(noisy).voiced.mean() > 0.9
    after_loud = np.concatenate([tone, 0.01 * tone])   # 1 % of the running peak, < 3 %
    track = yin(after_loud)
    assert track.voiced[:38].all() and not track.voiced[42:].any()
    assert yin(after_loud, silence_threshold=0.0).voiced.all()
    assert_allclose(yin(after_loud, silence_threshold=0.0).f0_hz, 150.0, rtol=0.01)


def test_silence_level_is_relative_to_the_running_peak():
    tone = harmonic(150.0)
    loud = yin(tone)
    for gain in (0.25, 0.1, 0.02, 0.003):   # peak down to −50 dBFS, below PEAK_FLOOR
        quiet = yin(gain * tone)
        assert_array_equal(quiet.voiced, loud.voiced)
        assert_allclose(quiet.f0_hz, loud.f0_hz, rtol=1e-9)
    # causal: quiet before loud is judged by the peak so far (Praat would gate it)
    before_loud = yin(np.concatenate([0.01 * tone, tone]))
    assert before_loud.voiced.all()
    # a stream's earlier peak counts as if its samples were in y
    assert not yin(0.01 * tone, running_peak=1.0).voiced.any()
    with pytest.raises(ParameterError, match='running_peak'):
        yin(tone, running_peak=-1.0)


@pytest.mark.parametrize('what', ['noise', 'tone', 'hum', 'dither'])
def test_minus_90_dbfs_stays_unvoiced(rng, what):
    """The running peak is floored at PEAK_FLOOR: a quiet stream is not all voice."""
    level = 10 ** (-90 / 20)
    t = np.arange(10 * SR) / SR
    y = {'noise': level * rng.standard_normal(len(t)),
         'tone': level * harmonic(150.0, 10.0) / np.abs(harmonic(150.0, 0.1)).max(),
         'hum': level * np.sin(2 * np.pi * 60.0 * t),
         'dither': rng.integers(-1, 2, len(t)) / 32768.0}[what]
    assert not yin(y).voiced.any()
    assert 20 * np.log10(PEAK_FLOOR * SILENCE_THRESHOLD) > -71   # the gate: −70 dBFS


@pytest.mark.parametrize('kwargs,match', [
    ({'voicing_threshold': 1.0}, 'voicing_threshold'),
    ({'silence_threshold': -0.1}, 'silence_threshold'),
])
def test_bad_voicing_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        yin(np.zeros(SR), **kwargs)


@pytest.mark.slow
def test_voicing_agrees_with_praat_on_real_speech(zeggs):
    y, sr = load_audio(zeggs['wav'])
    n_clips = max(1, round(len(y) / (10 * sr)))
    edges = np.linspace(0, len(y), n_clips + 1).astype(int)
    for a, b in zip(edges[:-1], edges[1:]):
        clip, praat_f0 = praat_on_our_grid(y[a:b], sr)
        error, gross = voicing_scores(yin(clip, sr=sr, fmin=60.0, fmax=500.0), praat_f0)
        assert error <= MAX_VOICING_ERROR, f'clip at {a / sr:.0f} s'
        assert gross < MAX_GROSS_ERROR, f'clip at {a / sr:.0f} s'


ESPEAK_TEXT = {
    'en-us': 'When a robot talks with its hands, each beat of the arm lands on a stressed '
             'syllable, and the listener follows the rhythm of the sentence more easily.',
    'en-gb': 'Robots that move their arms while they talk are easier to follow, and a beat '
             'on every stressed word makes the rhythm visible.',
    'de': 'Wenn ein Roboter mit den Händen spricht, fällt jeder Schlag des Arms auf eine '
          'betonte Silbe, und der Zuhörer folgt dem Rhythmus leichter.',
    'fr': 'Quand un robot parle avec ses mains, chaque geste du bras tombe sur une syllabe '
          'accentuée, et on suit mieux le rythme de la phrase.',
    'es': 'Cuando un robot habla con las manos, cada golpe del brazo cae en una sílaba '
          'acentuada, y el oyente sigue mejor el ritmo de la frase.',
}


@pytest.fixture(scope='module')
def espeak_voice(tmp_path_factory):
    """Return a function: (voice, pitch) -> the espeak-ng sentence at 16 kHz, made once."""
    made = {}

    def speech(voice, pitch):
        if (voice, pitch) not in made:
            path = tmp_path_factory.mktemp('espeak') / 'speech.wav'
            espeak(path, ESPEAK_TEXT[voice.split('+')[0]], voice=voice, speed=150,
                   pitch=pitch)
            made[voice, pitch] = load_audio(path)[0]
        return made[voice, pitch]
    return speech


@pytest.mark.parametrize('gain', [1.0, 0.25, 0.1])
@pytest.mark.parametrize('voice,pitch', [('en-us', 50), ('en-gb', 20), ('de', 70),
                                         ('fr', 35), ('es', 85), ('en-us+f3', 60)])
def test_voicing_agrees_with_praat_on_espeak(espeak_voice, voice, pitch, gain):
    """Praat's silence level is relative to the recording's peak; ours to the running peak."""
    clip, praat_f0 = praat_on_our_grid(gain * espeak_voice(voice, pitch))
    error, gross = voicing_scores(yin(clip), praat_f0)
    assert error <= MAX_VOICING_ERROR
    assert gross < MAX_GROSS_ERROR


def test_one_batch_difference_function_is_the_batched_loops(monkeypatch):
    """A single batch returned as it is gives what the loop's copies into the output did."""
    from gesture_synth.audio import pitch
    y = np.random.default_rng(4).standard_normal(40 * HOP_LENGTH + FRAME_LENGTH)
    n = 40
    whole = difference_function(y, n, tau_max=267)
    monkeypatch.setattr(pitch, '_BATCH', 7)
    assert_array_equal(difference_function(y, n, tau_max=267), whole)
    assert_array_equal(difference_function(y[:FRAME_LENGTH], 1, tau_max=267), whole[:1])
    assert difference_function(y, 0, tau_max=267).shape == (0, 268)


def test_kept_argument_checks_still_refuse_what_they_refused():
    y = np.zeros(FRAME_LENGTH)
    yin(y, sr=16000)
    with pytest.raises(ParameterError):
        yin(y, sr=16000.0)                 # typed: not the int's checked arguments
    for _ in range(2):                     # a failure is not kept: it raises again
        with pytest.raises(ParameterError):
            yin(y, fmin=20.0)
