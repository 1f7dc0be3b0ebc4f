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

"""Speech level of spans (vocal effort): known answers and a loop over the samples."""

import math

import numpy as np
import pytest

from gesture_synth.audio.speech_level import reference_level, span_levels
from gesture_synth.model.pool import GesturePool


def test_known_levels_of_steps():
    """1/3 at amplitude 1, 1/3 at 0.1 (−20 dB), 1/3 digital silence (floored at −30 dB)."""
    env = np.concatenate([np.full(80, 1.0), np.full(80, 0.1), np.zeros(80)])
    assert reference_level(env) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(span_levels(env, 80, [0, 1, 2, 0, 0.5], [1, 2, 3, 3, 1.5]),
                               [0.0, -20.0, -30.0, -50.0 / 3, -10.0], atol=1e-9)


def test_levels_equal_a_loop_over_the_samples(rng):
    env = np.exp(rng.normal(-3.0, 1.5, 900))
    rate = 80.0
    starts = rng.uniform(0, 10, 20)
    ends = starts + rng.uniform(0.05, 2.0, 20)
    ref = math.log(np.sort(env)[int(0.95 * (len(env) - 1))])     # close to the percentile
    got = span_levels(env, rate, starts, ends, reference=ref)
    for a, b, level in zip(starts, ends, got):
        i0, i1 = int(round(a * rate)), min(int(round(b * rate)), len(env))
        vals = [max(math.log(v), ref - 30.0 / (20.0 / math.log(10.0))) - ref
                for v in env[i0:i1]]
        assert level == pytest.approx(sum(vals) / len(vals) * 20.0 / math.log(10.0),
                                      abs=1e-9)


def test_reference_is_the_95th_percentile_and_scale_free(rng):
    env = np.exp(rng.normal(-3.0, 1.0, 500))
    assert reference_level(env) == pytest.approx(np.percentile(np.log(env), 95.0), abs=1e-12)
    spans = ([0.0, 1.0, 3.0], [1.0, 2.5, 6.0])
    np.testing.assert_allclose(span_levels(17.0 * env, 80, *spans),
                               span_levels(env, 80, *spans), atol=1e-9)


def test_empty_spans_and_empty_speech_are_nan():
    env = np.ones(80)
    assert np.isnan(span_levels(env, 80, [2.0], [3.0])).all()       # past the end
    assert np.isnan(span_levels(np.zeros(0), 80, [0.0], [1.0])).all()
    assert np.isnan(reference_level(np.zeros(0)))


def test_the_pool_keeps_its_levels_and_an_old_pool_has_none(rng):
    phrases = [rng.normal(0, 0.1, (n, 2)) for n in (5, 9, 7)]
    pool = GesturePool.from_phrases(['a', 'b'], 30.0, [0, 1, 0], phrases, np.ones((3, 4)) / 4,
                                    speech_level=[-3.0, -12.5, -30.0])
    d = pool.to_dict()
    np.testing.assert_array_equal(GesturePool.from_dict(d).speech_level, [-3.0, -12.5, -30.0])
    del d['speech_level']                               # as in a model file of before
    assert np.isnan(GesturePool.from_dict(d).speech_level).all()
