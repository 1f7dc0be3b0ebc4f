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

"""A gesture class of one phrase is absorbed by its nearest class (issue 20, part 4)."""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.model.branch_hmm import split_transmat, topology_mask
from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.model.lone_classes import absorb_lone_classes, phrase_counts
from gesture_synth.model.training import (default_settings, find_recordings, merge_repeats,
                                          train)


def segments_of(x):
    """Decode x as training does: Viterbi phrases, repeats of a branch joined."""
    return lambda hmm: [merge_repeats(s) for s in hmm.predict_segments(x)]


def poses_with_one_stray(rng, n_features=3):
    """Four poses; A, B, C alternate in 40 segments, D once, and D sits next to B."""
    poses = {'A': np.full(n_features, -4.0), 'B': np.full(n_features, 4.0),
             'C': np.r_[4.0, -4.0, 0.0][:n_features], 'D': np.full(n_features, 5.5)}
    order = ['A', 'B', 'C'] * 13 + ['A']
    order.insert(20, 'D')
    x, names = [], []
    for name in order:
        n = int(rng.integers(12, 20))
        x.append(poses[name] + rng.normal(scale=0.3, size=(n, n_features)))
        names += [name] * n
    return np.concatenate(x), np.array(names)


def test_without_branches_conditions_the_exits_on_the_kept_branches(rng):
    x, _ = poses_with_one_stray(rng)
    model = ParallelBranchHMM(4, 3, random_state=0).fit(x)
    kept = model.without_branches([0, 2, 3])
    p_self, p_adv, p_exit = split_transmat(model.transmat_, 4, 3)
    q_self, q_adv, q_exit = split_transmat(kept.transmat_, 3, 3)
    states = np.r_[0:3, 6:12]
    assert_allclose(q_self, p_self[states], rtol=0, atol=0)
    assert_allclose(q_adv, p_adv[states], rtol=0, atol=0)
    by_hand = p_exit[np.ix_([0, 2, 3], [0, 2, 3])]
    by_hand = by_hand / by_hand.sum(axis=1, keepdims=True) * (1 - p_self[[2, 8, 11]])[:, None]
    assert_allclose(q_exit, by_hand, rtol=1e-12, atol=1e-15)
    assert_allclose(kept.transmat_.sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(kept.transmat_[~topology_mask(3, 3)] == 0)
    assert_allclose(kept.means_, model.means_[states], rtol=0, atol=0)
    assert kept.branch_names_ == ['b0', 'b2', 'b3'] and model.n_branches_ == 4


def test_without_branches_refuses_bad_lists(rng):
    x, _ = poses_with_one_stray(rng)
    model = ParallelBranchHMM(2, 3, random_state=0).fit(x)
    for keep in ([], [0, 0], [2]):
        with pytest.raises(ParameterError, match='distinct branches'):
            model.without_branches(keep)


def test_a_one_phrase_class_goes_to_the_class_it_resembles(rng):
    x, truth = poses_with_one_stray(rng)
    model = ParallelBranchHMM(4, 3, random_state=0, n_init=3).fit(x)
    names = ['g0', 'g1', 'g2', 'g3']
    before = segments_of(x)(model)
    counts = phrase_counts(before, 4)
    assert counts.min() == 1                     # the stray pose D is a class of its own
    kept, kept_names, after, absorbed = absorb_lone_classes(model, names, segments_of(x))
    assert absorbed == {names[int(np.argmin(counts))]: 1}
    assert len(kept_names) == 3 and phrase_counts(after, 3).min() >= 2
    labels = np.concatenate([[lab] * n for lab, _, n in after[0]])
    b_class = np.bincount(labels[truth == 'B']).argmax()
    assert np.all(labels[truth == 'D'] == b_class)        # D's frames went to B, its nearest


def test_absorbing_stops_at_one_class(rng):
    x, _ = poses_with_one_stray(rng)
    model = ParallelBranchHMM(2, 3, random_state=0).fit(x)
    kept, names, _, absorbed = absorb_lone_classes(model, ['a', 'b'], segments_of(x),
                                                   min_phrases=10 ** 6)
    assert names == ['a'] or names == ['b']
    assert kept.n_branches_ == 1 and len(absorbed) == 1


@pytest.mark.slow
def test_training_keeps_no_class_of_one_phrase_and_reports_it(synthetic_corpus):
    # many classes on one take: some hold a single phrase before they are absorbed
    recordings = find_recordings(synthetic_corpus)[:1]
    model, report = train(recordings, default_settings(recordings, mode='unsupervised',
                                                       gesture_branches=20), progress=False)
    assert min(report.phrases_per_class.values()) >= 2
    assert report.absorbed_classes, 'expected a lone class on one take with 20 classes'
    assert len(model.class_names) == model.hsmm.n_states     # energy halves of the classes
    assert sorted(set(model.settings['class_parent'])) == list(range(
        model.gesture_hmm.n_branches_))
    assert model.gesture_hmm.n_branches_ == 20 - len(report.absorbed_classes)
    assert np.all(np.bincount(model.pool.labels, minlength=model.hsmm.n_states) >= 2)
    text = report.summary()
    assert 'gesture classes kept' in text and 'absorbed into their nearest' in text
    for name in report.absorbed_classes:
        assert name in text
