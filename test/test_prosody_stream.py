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
from numpy.testing import assert_allclose

from gesture_synth.audio_io import load_speech
from gesture_synth.errors import ParameterError
from gesture_synth.prosody import NormStats, ProsodyFrames, extract_frames, prosody_features
from gesture_synth.prosody_stream import RunningNorm, StreamingProsody, running_features
from gesture_synth.rhythm import rhythm_envelope


@pytest.fixture(scope='module')
def speech(sentence_wav):
    """Return the first 3 s of the espeak sentence at 16 kHz."""
    y, _ = load_speech(sentence_wav)
    return y[:48000].astype(np.float64)


def stream(y, chunk, **kwargs):
    """Push y in chunks; return (frames, feature rows, envelope, the streamer)."""
    s = StreamingProsody(**kwargs)
    frames, rows = [], []
    for i in range(0, len(y), chunk):
        new = s.push(y[i:i + chunk])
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
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        StreamingProsody(**kwargs)
