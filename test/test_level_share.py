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

"""The level share λ, chosen by leave-one-out retrieval on the pool: known answers."""

import numpy as np
import pytest

from gesture_synth.model.pool import GesturePool
from gesture_synth.synthesis.level_share import (fit_level_share, phrase_log_energy,
                                                 retrieval_error)


def speaker_pool(rng, *, energy_follows_level: bool, n=24):
    """One class of phrases whose speed rises with their speech level, or with their rhythm.

    Each phrase is a 1-channel sine of amplitude 0.1 rad at a frequency f: its mean squared
    speed is (0.1 · 2π f)² / 2. Its recorded level is f (in dB, any scale) when the energy
    follows the level, else noise; its rhythm vector is [f, 1] normalised when the energy
    follows the rhythm, else noise.
    """
    f = rng.uniform(0.5, 3.0, n)
    t = np.arange(60) / 30.0
    phrases = [0.1 * np.sin(2 * np.pi * fi * t)[:, None] for fi in f]
    noise = rng.uniform(0.5, 3.0, n)
    level = f if energy_follows_level else noise
    driver = noise if energy_follows_level else f
    rhythm = np.stack([driver, np.ones(n)], axis=1)
    rhythm /= rhythm.sum(axis=1, keepdims=True)
    return GesturePool.from_phrases(['j0'], 30.0, np.zeros(n, int), phrases, rhythm,
                                    speech_level=-10.0 * level)


def test_phrase_energy_of_a_sine():
    t = np.arange(300) / 30.0
    pool = GesturePool.from_phrases(['a', 'b'], 30.0, [0], [np.stack(
        [0.2 * np.sin(2 * np.pi * 0.5 * t), np.zeros_like(t)], axis=1)], [[1.0]])
    # mean of (0.2 · π cos)², by finite differences at 30 fps (a 1 % effect at 0.5 Hz)
    assert np.exp(phrase_log_energy(pool)[0]) == pytest.approx((0.2 * np.pi) ** 2 / 2,
                                                               rel=0.02)


@pytest.mark.parametrize('follows_level, expected', [(True, 1.0), (False, 0.0)])
def test_the_share_follows_what_predicts_the_energy(rng, follows_level, expected):
    pool = speaker_pool(rng, energy_follows_level=follows_level)
    assert fit_level_share(pool) == expected
    energy = phrase_log_energy(pool)
    assert retrieval_error(pool, expected, energy) < retrieval_error(pool, 1 - expected,
                                                                     energy)


def test_retrieval_error_is_a_leave_one_out_nearest_neighbour(rng):
    """λ = 1: each phrase's nearest other phrase by level alone, checked by a double loop."""
    pool = speaker_pool(rng, energy_follows_level=False, n=9)
    energy = phrase_log_energy(pool)
    want = []
    for i in range(len(pool)):
        gaps = [(abs(pool.speech_level[j] - pool.speech_level[i]), j)
                for j in range(len(pool)) if j != i]
        want.append(abs(energy[min(gaps)[1]] - energy[i]))
    assert retrieval_error(pool, 1.0, energy) == pytest.approx(np.mean(want), abs=1e-12)


def test_no_levels_or_no_pairs_give_the_paper(rng):
    pool = speaker_pool(rng, energy_follows_level=True)
    old = GesturePool(pool.channel_names, pool.fps, pool.labels, pool.offsets, pool.frames,
                      pool.rhythm)                      # a model file without levels
    assert fit_level_share(old) == 0.0
    single = GesturePool(pool.channel_names, pool.fps, np.arange(len(pool)), pool.offsets,
                         pool.frames, pool.rhythm, pool.speech_level)     # one per class
    assert fit_level_share(single) == 0.0


def test_the_synthesizer_fits_the_share_when_asked(rng):
    from gesture_synth.model.gesture_model import GestureModel
    from gesture_synth.synthesis.synthesizer import PAPER_SYNTHESIS, Synthesizer
    model = GestureModel.load(None)
    model.pool.speech_level = np.full(len(model.pool), np.nan)     # a pool without levels
    assert Synthesizer(model, level_share=None).level_share == 0.0
    model.pool.speech_level = rng.uniform(-30.0, 0.0, len(model.pool))
    assert Synthesizer(model).level_share == 0.0        # off by default
    assert Synthesizer(model, level_share=None).level_share == fit_level_share(model.pool)
    assert Synthesizer(model, level_share=0.75).level_share == 0.75
    assert Synthesizer(model, **PAPER_SYNTHESIS).level_share == 0.0
