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

"""The decoded class energy diagnostic, against series whose answer is known by construction."""

import numpy as np
import pytest

from gesture_synth.evaluation import follow
from gesture_synth.evaluation.decoded_energy import (class_energies, decoded_energy,
                                                     decoded_energy_correlation)
from gesture_synth.model.pool import GesturePool
from gesture_synth.timing import HOP_S

SR = 16000
FPS = 30.0


def test_class_energy_is_the_mean_log_squared_step_of_its_phrases():
    still = np.zeros((10, 2))
    steps = np.outer(np.arange(10), [0.1, 0.0])          # 0.1 rad per frame on one channel
    pool = GesturePool.from_phrases(['a', 'b'], FPS, [0, 1, 1], [still + 0.3, steps, 2 * steps],
                                    np.zeros((3, 1)))
    e = class_energies(pool, 3)
    assert e[1] == pytest.approx(np.mean([np.log(0.01), np.log(0.04)]), abs=1e-9)
    assert e[0] < -20                                     # still: the floor, not −inf
    assert np.isnan(e[2])                                 # no phrase of class 2


def test_each_motion_frame_takes_the_phrase_under_it():
    segs = [(0, 0, 40), (1, 40, 40)]                     # 1 s each on the 25 ms grid
    series = decoded_energy(segs, np.array([-5.0, -2.0]), 75, FPS)
    t = np.arange(75) / FPS
    expected = np.where(t < 40 * HOP_S - 1e-9, -5.0, -2.0)
    np.testing.assert_array_equal(series, expected)      # and past the end: the last phrase's


def _speech_with_loud_halves(seconds: float = 12.0) -> np.ndarray:
    """Tone whose level alternates every 1.5 s between two steps 20 dB apart (no pause)."""
    t = np.arange(int(seconds * SR)) / SR
    loud = (np.floor(t / 1.5) % 2).astype(bool)
    return np.sin(2 * np.pi * 200 * t) * np.where(loud, 0.5, 0.05), loud


def test_vivid_classes_under_loud_speech_correlate_and_under_quiet_speech_anticorrelate():
    y, _ = _speech_with_loud_halves()
    n = int(len(y) / SR * FPS)
    period = int(round(1.5 / HOP_S))
    segs = [(k % 2, k * period, period) for k in range(8)]   # class 1 exactly on the loud parts
    energies = np.array([-6.0, -2.0])
    following = decoded_energy_correlation(y, SR, segs, energies, n, FPS)
    inverted = decoded_energy_correlation(y, SR, segs, energies[::-1].copy(), n, FPS)
    env, _ = follow.interior_series(y, SR, np.zeros((n, 2)) + 0.0, FPS)
    assert len(env) == n                                 # no pause: every frame is interior
    assert following > 0.8
    assert inverted == pytest.approx(-following, abs=1e-12)


def test_one_class_everywhere_has_no_correlation_to_give():
    y, _ = _speech_with_loud_halves(4.0)
    n = int(len(y) / SR * FPS)
    assert np.isnan(decoded_energy_correlation(y, SR, [(0, 0, 160)], np.array([-3.0]), n, FPS))
