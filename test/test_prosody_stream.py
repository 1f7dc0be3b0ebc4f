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

"""Streaming prosody reproduces the batch extractor, chunk size whatever, in bounded memory."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gesture_synth.audio.io import load_speech
from gesture_synth.errors import ParameterError
from gesture_synth.audio.prosody import NormStats, ProsodyFrames, extract_frames, prosody_features
from gesture_synth.audio.streaming import RunningNorm, StreamingProsody, running_features
from gesture_synth.audio.rhythm import rhythm_envelope


@pytest.fixture(scope='module')
def speech(sentence_wav):
    """Return the first 3 s of the espeak sentence at 16 kHz."""
    y, _ = load_speech(sentence_wav)
    return y[:48000].astype(np.float64)


def stream(y, chunk, **kwargs):
    """Push y in chunks; return (frames, feature rows, envelope, the streamer).

    chunk is a size, or an array of sizes for chunks of varying length.
    """
    s = StreamingProsody(**kwargs)
    frames, rows = [], []
    edges = (range(0, len(y), chunk) if np.isscalar(chunk)
             else np.r_[0, np.cumsum(chunk)[np.cumsum(chunk) < len(y)]])
    ends = list(edges[1:]) + [len(y)]
    for i, j in zip(edges, ends):
        new = s.push(y[i:j])
        frames.append(new)
        rows.append(s.features(new))
        assert s._fill < s.frame_length and s._buf.shape == (s.frame_length,)
    rows.append(s.flush_features())
    return ProsodyFrames.concatenate(frames), np.vstack(rows), s.take_envelope(), s


@pytest.mark.parametrize('chunk', [1, 37, 400, 16000])
def test_stream_equals_batch(speech, chunk):
    y = speech[:12000] if chunk == 1 else speech
    batch = extract_frames(y)
    frames, rows, env, s = stream(y, chunk)
    assert len(frames) == len(batch) == s.n_frames
    for field in dataclasses.fields(ProsodyFrames):
        assert_allclose(getattr(frames, field.name), getattr(batch, field.name),
                        rtol=0, atol=1e-6)
    assert rows.shape == (len(batch), 6) and s.n_features == len(batch)
    assert_allclose(rows, running_features(batch), rtol=0, atol=1e-9)
    assert_allclose(env, rhythm_envelope(y)[0], rtol=0, atol=1e-12)


def assert_frames_equal(got, want):
    """Assert that two ProsodyFrames agree, the voicing exactly."""
    assert len(got) == len(want)
    assert_array_equal(got.voiced, want.voiced)
    for field in dataclasses.fields(ProsodyFrames):
        assert_allclose(getattr(got, field.name), getattr(want, field.name),
                        rtol=0, atol=1e-6)


@pytest.fixture
def changing_level(speech):
    """Return the sentence at 0.05×, then 1×, then 0.02×: the running peak steps up mid-way."""
    gain = np.repeat([0.05, 1.0, 0.02], [16000, 16000, 16000])
    return speech * gain


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_random_chunks_carry_the_running_peak(changing_level, seed):
    y = changing_level
    batch = extract_frames(y)
    sizes = np.random.default_rng(seed).integers(1, 3000, size=len(y))
    frames, _, _, s = stream(y, sizes, rhythm=False)
    assert_frames_equal(frames, batch)
    assert s.running_peak == np.abs(y).max()
    # the carried peak matters: the 0.02× part alone would be its own peak
    tail = extract_frames(y[32000:])
    assert batch.voiced[-len(tail):].sum() < 0.5 * tail.voiced.sum()
    # and the 0.05× start is judged by itself, as the sentence at full level
    start = extract_frames(y[:16000] / 0.05)
    assert np.mean(batch.voiced[:len(start)] != start.voiced) < 0.01


def test_voicing_thresholds_pass_through(changing_level, rng):
    kwargs = {'voicing_threshold': 0.7, 'silence_threshold': 0.1}
    batch = extract_frames(changing_level, **kwargs)
    frames, _, _, s = stream(changing_level, rng.integers(1, 2000, size=len(changing_level)),
                             rhythm=False, **kwargs)
    assert_frames_equal(frames, batch)
    assert (s.voicing_threshold, s.silence_threshold) == (0.7, 0.1)
    assert batch.voiced.sum() < extract_frames(changing_level).voiced.sum()


def test_feature_rows_lag_by_the_delta_width(speech):
    s = StreamingProsody(delta_width=3, rhythm=False)
    new = s.push(speech[:800 + 9 * 400])
    assert len(new) == 10
    assert len(s.features(new)) == 7
    assert len(s.features(s.push(speech[4400:4800]))) == 1
    assert len(s.flush_features()) == 3


def test_cumulative_norm_converges_to_utterance_stats(speech):
    frames = extract_frames(speech)
    stats = NormStats.from_frames(frames)
    norm = RunningNorm(prior=stats, prior_weight_s=1e-6, halflife_s=None)
    out = norm.update(frames)
    assert_allclose(out[-1, [0, 2]], prosody_features(frames)[-1, [0, 2]], atol=1e-6)


def test_prior_rules_the_first_frames(speech):
    frames = extract_frames(speech[:4000])
    prior = NormStats(mean=np.array([-5.0, 5.0, 0.5]), std=np.array([1.0, 1.0, 1.0]))
    out = RunningNorm(prior=prior, prior_weight_s=1e4).update(frames)
    assert_allclose(out[:, 0], frames.intensity + 5.0, rtol=1e-3, atol=1e-3)


def test_halflife_forgets(rng):
    n = 4000
    loud = ProsodyFrames(time_s=np.arange(n) * 0.025, intensity=np.r_[np.zeros(n // 2),
                         np.full(n // 2, 10.0)] + rng.normal(0, 1, n),
                         f0_hz=np.zeros(n), confidence=np.zeros(n), voiced=np.zeros(n, bool))
    fast = running_features(loud, halflife_s=2.0)
    slow = running_features(loud, halflife_s=None)
    assert abs(fast[-100:, 0].mean()) < 0.3
    assert slow[-100:, 0].mean() > 0.5


@pytest.mark.parametrize('kwargs,match', [
    ({'sr': 44100}, 'resample before pushing'),
    ({'delta_width': 0}, 'delta_width'),
    ({'fmin': 10.0}, 'fmin'),
    ({'halflife_s': -1.0}, 'halflife_s'),
    ({'voicing_threshold': 1.5}, 'voicing_threshold'),
    ({'silence_threshold': -0.1}, 'silence_threshold'),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        StreamingProsody(**kwargs)


def _general_rows(self, norm):
    """Return the rows of one new frame by the general path (the reference form)."""
    context = np.concatenate([self._context, norm])
    rows = self._rows(context)
    self._context = context[-2 * self.delta_width:]
    return rows


@pytest.mark.parametrize('width', [1, 2, 3])
def test_one_frame_rows_are_the_general_paths_to_the_bit(speech, monkeypatch, width):
    """The scalar delta of a one-frame push gives the rows the array path gives."""
    hop = 400
    y = np.concatenate([speech, np.zeros(4000), -speech[:8000]])
    _, fast, _, _ = stream(y, hop, delta_width=width)
    monkeypatch.setattr(StreamingProsody, '_next_row', _general_rows)
    _, slow, _, _ = stream(y, hop, delta_width=width)
    assert fast.shape == slow.shape and len(fast) > 100
    assert np.array_equal(fast, slow)
    assert np.array_equal(np.signbit(fast), np.signbit(slow))


def test_running_norm_raw_matrix_is_column_stacks(rng):
    """The raw [I, log F0, c] fill of RunningNorm gives the column-stacked rows."""
    n = 200
    voiced = rng.random(n) > 0.4
    frames = ProsodyFrames(time_s=np.arange(n) * 0.025, intensity=rng.normal(-8, 3, n),
                           f0_hz=np.where(voiced, rng.uniform(80, 300, n), 0.0),
                           confidence=rng.random(n), voiced=voiced)
    from gesture_synth.audio.streaming import _running_norm
    from gesture_synth.audio.prosody import STD_FLOOR
    norm = RunningNorm()
    sums, decay = norm._sums.copy(), norm._decay
    raw = np.column_stack([frames.intensity, np.log(np.where(voiced, frames.f0_hz, 1.0)),
                           frames.confidence])
    want = np.empty_like(raw)
    _running_norm(raw, voiced, sums, decay, STD_FLOOR, np.nan, want)
    assert np.array_equal(norm.update(frames), want)
