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

"""Settings chosen from data: the emission weight and the number of gesture classes."""

import numpy as np
import pytest

from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.errors import ParameterError
from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.model_selection import (choose_emission_weight, choose_gesture_classes,
                                                 decoded_phrase_count, split_takes, WEIGHT_GRID,
                                                 with_weight)


def sampled(rng, n_utt=6, n_seg=12):
    """Utterances sampled from an HSMM whose labels repeat (correlated frames)."""
    m, k, dm = 3, 4, 60
    n = np.arange(1, dm + 1)
    D = np.stack([np.exp(-0.5 * ((n - mu) / 4.0) ** 2) for mu in (12, 20, 30)])
    D /= D.sum(axis=1, keepdims=True)
    A = np.array([[0, .5, .5], [.5, 0, .5], [.5, .5, 0]])
    B = np.array([[.7, .1, .1, .1], [.1, .7, .1, .1], [.1, .1, .4, .4]])
    truth = HSMM(np.ones(m) / m, A, B, D)
    seqs = [truth.sample(n_seg, rng) for _ in range(n_utt)]
    # every label is repeated 3 times: three frames per independent observation
    labels = [np.repeat(lab, 3) for _, lab in seqs]
    segments = [[(s, 3 * a, 3 * d) for s, a, d in seg] for seg, _ in seqs]
    counted = HSMM.estimate(list(zip(segments, labels)), n_states=m, n_labels=k, d_max=3 * dm)
    return counted, labels, sum(len(s) for s in segments)


def test_chosen_weight_is_the_best_of_the_grid(rng):
    hsmm, labels, n_phrases = sampled(rng)
    w = choose_emission_weight(hsmm, labels, n_phrases)
    miss = {g: abs(np.log(max(decoded_phrase_count(with_weight(hsmm, g), labels), 1)
                          / n_phrases)) for g in WEIGHT_GRID}       # brute force
    assert miss[w] == pytest.approx(min(miss.values()))
    # the count it reproduces is the clustering's, within a quarter-octave step
    got = decoded_phrase_count(with_weight(hsmm, w), labels)
    assert 0.8 < got / n_phrases < 1.25


def test_weight_arguments_are_checked(rng):
    hsmm, labels, _ = sampled(rng, n_utt=1, n_seg=3)
    with pytest.raises(ParameterError, match='n_phrases'):
        choose_emission_weight(hsmm, labels, 0)
    with pytest.raises(ParameterError, match='grid'):
        choose_emission_weight(hsmm, labels, 3, grid=[1.0, 0.5])


def test_split_holds_out_the_end_of_every_take():
    x = np.arange(30, dtype=float)[:, None]
    fit, lf, score, ls = split_takes(x, [12, 18])
    assert lf == [8, 12] and ls == [4, 6]
    np.testing.assert_array_equal(score[:4, 0], [8, 9, 10, 11])


def test_class_count_of_data_with_three_kinds_of_motion(rng):
    # three well separated kinds of phrase, each a 2-state left-to-right pattern
    means = np.array([[0, 0], [3, 3], [-3, 3], [3, -3], [-3, -3], [6, 0]], dtype=float)
    parts = []
    for kind in rng.integers(0, 3, 60):
        for state in range(2):
            parts.append(means[2 * kind + state] + 0.3 * rng.standard_normal((10, 2)))
    x = np.concatenate(parts)
    scores = {}
    got = choose_gesture_classes(x, [len(x)], n_states=2, n_iter=8, seed=0, grid=(1, 3),
                                 progress=scores.__setitem__)
    assert got == 3 and scores[3] > scores[1]
    # by hand: the same fits, scored on the held-out end of the take
    fit, lf, score, ls = split_takes(x, [len(x)])
    ll = ParallelBranchHMM(3, 2, n_iter=8, random_state=0).fit(fit, lengths=lf).score(score)
    assert scores[3] == pytest.approx(ll / len(score))
    with pytest.raises(ParameterError, match='too few'):
        choose_gesture_classes(x[:10], [10], n_states=2, n_iter=2, seed=0, grid=(40,))
