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

"""Tests of the parallel-branch HMM: hmmlearn as reference, data with a known truth."""

import io
import itertools

from hmmlearn import hmm
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from scipy.optimize import linear_sum_assignment

from gesture_synth.model.branch_hmm import initial_transmat, topology_mask
from gesture_synth.model.clustering import (GESTURE_BRANCHES, GESTURE_STATES, ParallelBranchHMM,
                                            PROSODY_BRANCHES, PROSODY_STATES)
from gesture_synth.errors import ModelFileError, ParameterError


def matched_agreement(truth: np.ndarray, labels: np.ndarray) -> float:
    """Frame-wise agreement after the best one-to-one matching of cluster ids."""
    counts = np.zeros((truth.max() + 1, labels.max() + 1))
    np.add.at(counts, (truth, labels), 1)
    rows, cols = linear_sum_assignment(-counts)
    return counts[rows, cols].sum() / len(truth)


def piecewise(rng, n_classes=4, n_features=3, n_segments=70, durations=(10, 25), noise=0.6):
    """Segments of known classes: each class a ramp between two class poses, plus noise."""
    poses = rng.normal(scale=3.0, size=(n_classes, 2, n_features))
    x, y, prev = [], [], -1
    for _ in range(n_segments):
        k = prev
        while k == prev:
            k = int(rng.integers(n_classes))
        prev = k
        n = int(rng.integers(*durations))
        r = np.linspace(0.0, 1.0, n)[:, None]
        x.append(poses[k, 0] * (1 - r) + poses[k, 1] * r * 0.3 + poses[k, 0] * r * 0.7
                 + rng.normal(scale=noise, size=(n, n_features)))
        y += [k] * n
    return np.concatenate(x), np.array(y)


def random_expanded(rng, m, n, d):
    """Return a random hmmlearn model with the parallel-branch topology (the reference)."""
    ref = hmm.GaussianHMM(m * n, covariance_type='diag', init_params='', params='')
    ref.startprob_ = np.zeros(m * n)
    ref.startprob_[::n] = rng.dirichlet(np.ones(m))
    trans = initial_transmat(m, n, 3.0) * rng.uniform(0.5, 1.5, size=(m * n, m * n))
    ref.transmat_ = trans / trans.sum(axis=1, keepdims=True)
    ref.means_ = rng.normal(scale=2.0, size=(m * n, d))
    ref.covars_ = rng.uniform(0.5, 1.5, size=(m * n, d))
    return ref


def test_defaults_are_the_papers():
    assert (PROSODY_BRANCHES, PROSODY_STATES) == (16, 3)
    assert (GESTURE_BRANCHES, GESTURE_STATES) == (40, 10)


@pytest.mark.parametrize('n', [1, 3])
def test_score_and_decode_equal_hmmlearn(rng, n):
    ref = random_expanded(rng, 3, n, 2)
    x, _ = ref.sample(120, random_state=1)
    model = ParallelBranchHMM(3, n).fit(x[:60])  # any fitted model, then overwrite its params
    model.hmm_.startprob_ = ref.startprob_
    model.hmm_.transmat_ = ref.transmat_
    model.hmm_.means_ = ref.means_
    model.hmm_.covars_ = ref._covars_
    lengths = [50, 70]
    assert_allclose(model.score(x, lengths), ref.score(x, lengths), rtol=1e-10)
    _, states = ref.decode(x, lengths, algorithm='viterbi')
    assert_array_equal(model.predict_states(x, lengths), states)
    assert_array_equal(model.predict(x, lengths), states // n)


def test_estep_posteriors_equal_hmmlearn(rng):
    ref = random_expanded(rng, 3, 2, 2)
    x, _ = ref.sample(80, random_state=2)
    model = ParallelBranchHMM(3, 2).fit(x)
    for name in ('startprob_', 'transmat_', 'means_', '_covars_'):
        setattr(model.hmm_, name, getattr(ref, name))
    _, post = ref.score_samples(x)
    ours = model.hmm_
    stats, logprob = ours._do_estep(x, np.array([len(x)]))
    assert_allclose(logprob, ref.score(x), rtol=1e-10)
    assert_allclose(stats['post'], post.sum(axis=0), rtol=1e-8, atol=1e-10)
    ref_stats = ref._initialize_sufficient_statistics()
    ref.implementation, ref.params = 'log', 'stmc'
    lattice, _, p, fwd, bwd = ref._fit_log(x)
    ref._accumulate_sufficient_statistics(ref_stats, x, lattice, p, fwd, bwd)
    assert_allclose(stats['trans'], ref_stats['trans'], rtol=1e-8, atol=1e-10)
    assert_allclose(stats['obs'], ref_stats['obs'], rtol=1e-8, atol=1e-10)


def test_unsupervised_recovers_piecewise_classes(rng):
    x, y = piecewise(rng)
    model = ParallelBranchHMM(4, 3, n_init=3, random_state=0).fit(x)
    assert matched_agreement(y, model.predict(x)) >= 0.9


def test_unsupervised_recovers_a_sampled_model(rng):
    m, n, d = 4, 3, 4
    ref = random_expanded(rng, m, n, d)
    centres = rng.normal(scale=5.0, size=(m, d))
    ref.means_ = np.repeat(centres, n, axis=0) + rng.normal(scale=1.0, size=(m * n, d))
    ref.covars_ = np.full((m * n, d), 0.3)
    x, states = ref.sample(1500, random_state=3)
    model = ParallelBranchHMM(m, n, n_init=3, random_state=0).fit(x)
    assert matched_agreement(states // n, model.predict(x)) >= 0.9


@pytest.mark.parametrize('covariance_type', ['diag', 'full', 'spherical', 'tied'])
def test_forbidden_transitions_stay_exactly_zero(rng, covariance_type):
    x, _ = piecewise(rng, n_segments=30)
    model = ParallelBranchHMM(3, 4, covariance_type=covariance_type, random_state=0).fit(x)
    mask = topology_mask(3, 4)
    assert np.all(model.transmat_[~mask] == 0.0)
    assert np.all(model.transmat_[mask] > 0.0)
    assert np.all(np.delete(model.startprob_, np.arange(0, 12, 4)) == 0.0)
    assert_allclose(model.transmat_.sum(axis=1), 1.0, rtol=1e-12)


def test_segments_tile_each_sequence(rng):
    x, _ = piecewise(rng, n_segments=40)
    lengths = [200, len(x) - 200]
    model = ParallelBranchHMM(4, 3, random_state=0).fit(x, lengths)
    labels = model.predict(x, lengths)
    offset = 0
    for segs, length in zip(model.predict_segments(x, lengths), lengths):
        starts = [s for _, s, _ in segs]
        sizes = [z for _, _, z in segs]
        assert starts[0] == 0 and sum(sizes) == length
        assert_array_equal(np.diff(starts), sizes[:-1])
        assert min(sizes[:-1]) >= 3  # a whole branch visit lasts at least N frames
        expanded = np.concatenate([[b] * z for b, _, z in segs])
        assert_array_equal(expanded, labels[offset:offset + length])
        offset += length


def test_deterministic_with_random_state(rng):
    x, _ = piecewise(rng, n_segments=30)
    a = ParallelBranchHMM(3, 3, n_init=2, random_state=7).fit(x)
    b = ParallelBranchHMM(3, 3, n_init=2, random_state=7).fit(x)
    assert_array_equal(a.transmat_, b.transmat_)
    assert_array_equal(a.means_, b.means_)


@pytest.mark.parametrize('covariance_type', ['diag', 'full'])
def test_to_dict_round_trip_through_npz(rng, covariance_type):
    x, _ = piecewise(rng, n_segments=30)
    model = ParallelBranchHMM(3, 3, covariance_type=covariance_type, random_state=0,
                              branch_names=['a', 'b', 'c']).fit(x)
    d = model.to_dict()
    assert all(isinstance(v, np.ndarray) and v.dtype != object for v in d.values())
    buf = io.BytesIO()
    np.savez(buf, **d)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as f:
        back = ParallelBranchHMM.from_dict(dict(f))
    assert back.branch_names_ == ['a', 'b', 'c']
    assert_array_equal(back.predict_states(x), model.predict_states(x))
    assert_allclose(back.score(x), model.score(x), rtol=1e-12)


def test_from_dict_refuses_bad_dicts(rng):
    x, _ = piecewise(rng, n_segments=20)
    d = ParallelBranchHMM(2, 3, random_state=0).fit(x).to_dict()
    with pytest.raises(ModelFileError, match='not a parallel-branch HMM'):
        ParallelBranchHMM.from_dict({k: v for k, v in d.items() if k != 'means'})
    bad = dict(d, transmat=np.full_like(d['transmat'], 1.0 / 6))
    with pytest.raises(ModelFileError, match='forbids'):
        ParallelBranchHMM.from_dict(bad)
    with pytest.raises(ModelFileError, match='newer'):
        ParallelBranchHMM.from_dict(dict(d, format=np.array(99)))


def seeds_from_truth(y, names, per_label=2):
    """Return the first few true segments of every class as labelled spans."""
    edges = np.flatnonzero(np.diff(np.concatenate([[-1], y, [-1]])))
    spans = [(int(y[a]), int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
    seeds = []
    for k, name in enumerate(names):
        seeds += [(name, a, b) for c, a, b in spans if c == k][:per_label]
    return seeds


def test_semi_supervised_finds_the_seeded_classes(rng):
    names = ['beat', 'rest', 'wave']
    x, y = piecewise(rng, n_classes=3, n_segments=60)
    model = ParallelBranchHMM(2, 3, random_state=0)
    model.fit_semi_supervised(x, seeds_from_truth(y, names))
    assert model.branch_names_ == ['rest', 'beat', 'wave', 'other_0']
    pred = model.predict(x)
    assert matched_agreement(y, pred) >= 0.9
    by_name = np.array([model.branch_names_.index(nm) for nm in names])
    assert np.mean(by_name[y] == pred) >= 0.9  # each label's branch is where its frames go


@pytest.mark.parametrize('covariance_type', ['diag', 'tied'])
def test_semi_supervised_can_drop_the_other_branches(rng, covariance_type):
    names = ['beat', 'rest', 'wave']
    x, y = piecewise(rng, n_classes=3, n_segments=60)
    model = ParallelBranchHMM(2, 3, random_state=0, covariance_type=covariance_type)
    model.fit_semi_supervised(x, seeds_from_truth(y, names), drop_other=True)
    assert model.branch_names_ == ['rest', 'beat', 'wave']
    pred = model.predict(x)
    assert set(np.unique(pred)) <= {0, 1, 2}
    by_name = np.array([model.branch_names_.index(nm) for nm in names])
    assert np.mean(by_name[y] == pred) >= 0.9
    assert np.all(model.transmat_[~topology_mask(3, 3)] == 0)


def test_semi_supervised_max_branches_drops_labels_with_a_warning(rng):
    names = ['beat', 'rest', 'wave']
    x, y = piecewise(rng, n_classes=3, n_segments=40)
    model = ParallelBranchHMM(2, 3, n_iter=3, random_state=0)
    with pytest.warns(UserWarning, match='dropping seed labels'):
        model.fit_semi_supervised(x, seeds_from_truth(y, names), max_branches=3)
    assert model.branch_names_ == ['rest', 'beat', 'other_0']


@pytest.mark.parametrize('change, match', [
    (lambda x: np.where(np.arange(x.size).reshape(x.shape) == 7, np.nan, x), 'non-finite'),
    (lambda x: x[:10], 'need at least'),
    (lambda x: x[:, 0], '2-D'),
])
def test_bad_features_are_refused(rng, change, match):
    x, _ = piecewise(rng, n_segments=20)
    with pytest.raises(ParameterError, match=match):
        ParallelBranchHMM(4, 3).fit(change(x))


@pytest.mark.parametrize('kwargs, match', [
    ({'n_branches': 0}, 'n_branches'), ({'n_states': 1.5}, 'n_states'),
    ({'covariance_type': 'banded'}, 'covariance_type'), ({'init': 'random'}, 'init'),
    ({'min_covar': 0.0}, 'min_covar'),
])
def test_bad_parameters_are_refused(rng, kwargs, match):
    x, _ = piecewise(rng, n_segments=20)
    args = dict({'n_branches': 2, 'n_states': 3}, **kwargs)
    with pytest.raises(ParameterError, match=match):
        ParallelBranchHMM(args.pop('n_branches'), args.pop('n_states'), **args).fit(x)


@pytest.mark.parametrize('seeds, lengths, match', [
    ([('rest', 0, 10_000)], None, 'outside the data'),
    ([('rest', -5, 10)], None, 'outside the data'),
    ([('rest', 95, 110)], [100, None], 'crosses the end of sequence 0'),
    ([('rest', 0, 2)], None, 'at least n_states'),
    ([('rest', 0, 20), ('beat', 10, 30)], None, 'overlaps'),
    ([], None, 'empty'),
    ([('rest', 0)], None, r'\(label, start_frame, end_frame\)'),
])
def test_bad_seeds_are_refused(rng, seeds, lengths, match):
    x, _ = piecewise(rng, n_segments=20)
    if lengths is not None:
        lengths = [lengths[0], len(x) - lengths[0]]
    with pytest.raises(ParameterError, match=match):
        ParallelBranchHMM(2, 3).fit_semi_supervised(x, seeds, lengths=lengths)


def test_unfitted_and_mismatched_inputs_are_refused(rng):
    x, _ = piecewise(rng, n_segments=20)
    with pytest.raises(ParameterError, match='not fitted'):
        ParallelBranchHMM(2, 3).predict(x)
    model = ParallelBranchHMM(2, 3, random_state=0).fit(x)
    with pytest.raises(ParameterError, match='fitted on 3'):
        model.predict(x[:, :2])
    with pytest.raises(ParameterError, match='lengths'):
        model.predict(x, lengths=[5, 5])


def brute_force_posteriors(start, transmat, loglik):
    """Exact log P(x) and state posteriors by enumerating every state path (tiny inputs)."""
    n_frames, n_total = loglik.shape
    log_a = np.log(np.where(transmat > 0, transmat, np.finfo(float).tiny))
    log_a[transmat == 0] = -np.inf
    with np.errstate(divide='ignore'):
        log_start = np.log(start)
    paths = np.array(list(itertools.product(range(n_total), repeat=n_frames)))
    lp = (log_start[paths[:, 0]] + log_a[paths[:, :-1], paths[:, 1:]].sum(axis=1)
          + loglik[np.arange(n_frames)[None, :], paths].sum(axis=1))
    top = lp[np.isfinite(lp)].max()
    w = np.exp(lp - top)
    post = np.zeros((n_frames, n_total))
    for t in range(n_frames):
        np.add.at(post[t], paths[:, t], w)
    return top + np.log(w.sum()), post / w.sum()


def loglik_as_written(means, covars, x):
    """diagonal_loglik as it was before its in-place sums: one expression (reference)."""
    var = np.maximum(np.broadcast_to(np.asarray(covars).reshape(len(means), -1),
                                     means.shape), np.finfo(float).tiny)
    centre = means.mean(axis=0)
    xc, mc = x - centre, means - centre
    prec = 1.0 / var
    const = np.log(2 * np.pi) * x.shape[1] + np.log(var).sum(axis=1) \
        + (mc ** 2 * prec).sum(axis=1)
    quad = (xc ** 2) @ prec.T - 2.0 * xc @ (mc * prec).T
    return np.ascontiguousarray(-0.5 * (quad + const))


@pytest.mark.parametrize('covariance_type', ['diag', 'spherical'])
def test_diagonal_loglik_is_the_expression_to_the_bit(rng, covariance_type):
    from gesture_synth.model.branch_gaussians import diagonal_loglik
    for s, d, t in ((1, 1, 1), (48, 6, 3000), (7, 3, 0), (400, 12, 257)):
        means = rng.normal(scale=3.0, size=(s, d))
        covars = rng.uniform(1e-3, 5.0, (s, d) if covariance_type == 'diag' else s)
        x = rng.normal(scale=4.0, size=(t, d))
        got = diagonal_loglik(means, covars, x)
        assert got.flags.c_contiguous
        assert got.tobytes() == loglik_as_written(means, covars, x).tobytes()
