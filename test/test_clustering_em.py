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

"""Baum–Welch never lowers the likelihood (issue 20, part 4: a healthy estimator).

Every M-step's parameters are recorded while the parallel-branch HMM trains, and the
likelihood of the training data under each is computed by a reference that shares no code
with the estimator: hmmlearn's dense log-space forward pass, or, where seed frames are
pinned (§2.2.1), a numpy forward pass over the dense matrix with the pinning penalty in the
emissions. EM is monotone in the likelihood it maximises, so any drop is a bug of the
M-step (hmmlearn's default covariance prior made it MAP-EM: −3,027 nats in one iteration
on the ZEGGS take, M_g = 40).
"""

import logging

from hmmlearn import hmm
import numpy as np
import pytest
from scipy.special import logsumexp

from gesture_synth.model import branch_em
from gesture_synth.model._branch_kernels import _log_forward_backward
from gesture_synth.model.branch_hmm import initial_transmat, join_transmat, split_transmat
from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.model.model_selection import split_takes
from gesture_synth.model.training import (default_settings, find_recordings, load_take,
                                          Recording, train, TrainingSettings)

from test_clustering import brute_force_posteriors, piecewise, seeds_from_truth


@pytest.fixture
def m_steps(monkeypatch):
    """Record (parameters before, parameters after, penalty, X, lengths) of every M-step."""
    log = []
    original_estep, original_mstep = (branch_em._BranchGaussianHMM._do_estep,
                                      branch_em._BranchGaussianHMM._do_mstep)

    def estep(self, X, lengths):
        self._recorded_data = (X, np.asarray(lengths))
        return original_estep(self, X, lengths)

    def mstep(self, stats):
        before = parameters(self)
        original_mstep(self, stats)
        log.append((before, parameters(self), self.penalty, *self._recorded_data))

    monkeypatch.setattr(branch_em._BranchGaussianHMM, '_do_estep', estep)
    monkeypatch.setattr(branch_em._BranchGaussianHMM, '_do_mstep', mstep)
    return log


def parameters(model) -> dict:
    """Copy the expanded model's parameters."""
    return {'covariance_type': model.covariance_type, 'startprob': model.startprob_.copy(),
            'transmat': model.transmat_.copy(), 'means': model.means_.copy(),
            'covars': np.array(model._covars_, copy=True)}


def hmmlearn_loglik(params: dict, x: np.ndarray, lengths: np.ndarray) -> float:
    """Log-likelihood by hmmlearn's own dense forward pass in log space (the reference)."""
    ref = hmm.GaussianHMM(len(params['startprob']), covariance_type=params['covariance_type'],
                          implementation='log', init_params='', params='')
    ref.startprob_, ref.transmat_ = params['startprob'], params['transmat']
    ref.means_, ref.covars_ = params['means'], params['covars']
    ref.n_features = x.shape[1]
    return float(ref.score(x, lengths))


def pinned_loglik(params: dict, x: np.ndarray, lengths: np.ndarray,
                  penalty: np.ndarray) -> float:
    """Log of Σ over paths of P(path) ∏ N(x_t) exp(penalty_t): dense numpy forward (diag)."""
    var = params['covars']
    ll = -0.5 * (np.log(2 * np.pi * var).sum(axis=1)[None, :]
                 + (((x[:, None, :] - params['means'][None]) ** 2) / var[None]).sum(axis=2))
    ll = ll + penalty
    with np.errstate(divide='ignore'):
        log_a, log_pi = np.log(params['transmat']), np.log(params['startprob'])
    total, start = 0.0, 0
    for n in lengths:
        alpha = log_pi + ll[start]
        for t in range(start + 1, start + n):
            alpha = logsumexp(alpha[:, None] + log_a, axis=0) + ll[t]
        total += logsumexp(alpha)
        start += n
    return float(total)


def likelihood_path(log: list) -> list:
    """Per fit, the reference log-likelihood before the first and after every M-step."""
    paths, current = [], None
    for i, (before, after, penalty, x, lengths) in enumerate(log):
        def score(p):
            if penalty is None:
                return hmmlearn_loglik(p, x, lengths)
            return pinned_loglik(p, x, lengths, penalty)
        fresh = i == 0 or not all(np.array_equal(before[k], log[i - 1][1][k])
                                  for k in ('startprob', 'transmat', 'means', 'covars'))
        if fresh:
            current = [score(before)]
            paths.append(current)
        current.append(score(after))
    return paths


def assert_never_decreases(paths: list) -> None:
    """Every step of every fit keeps or raises the likelihood (to rounding)."""
    assert paths
    for path in paths:
        path = np.asarray(path)
        slack = 1e-7 * np.abs(path[:-1]) + 1e-6
        assert np.all(np.diff(path) >= -slack), np.round(np.diff(path), 3)


@pytest.mark.slow
@pytest.mark.parametrize('covariance_type', ['diag', 'full'])
def test_em_never_lowers_the_likelihood_with_few_frames_per_state(rng, m_steps,
                                                                  covariance_type):
    # 40 branches of 10 states on ~1,200 frames: 3 frames a state, the regime of M_g = 40
    # on a minute of motion; noise of the features' smallest spread on ZEGGS (sd 0.08), where
    # a covariance prior of 0.01 outweighs the data of a state (it did with 'full')
    x, _ = piecewise(rng, n_segments=70, noise=0.08)
    ParallelBranchHMM(40, 10, n_iter=3, random_state=0,
                      covariance_type=covariance_type).fit(x)
    assert_never_decreases(likelihood_path(m_steps))


def test_m_step_is_the_weighted_maximum_likelihood_estimate(rng, m_steps):
    # the M-step against moments weighted by hmmlearn's own posteriors: the maximiser of the
    # expected complete-data log-likelihood, each variance floored at min_covar
    x, _ = piecewise(rng, n_segments=30, noise=0.05)
    ParallelBranchHMM(4, 3, n_iter=1, random_state=0, min_covar=1e-3).fit(x)
    (before, after, _, _, _), = m_steps
    ref = hmm.GaussianHMM(12, covariance_type='diag', implementation='log', init_params='',
                          params='')
    ref.startprob_, ref.transmat_ = before['startprob'], before['transmat']
    ref.means_, ref.covars_ = before['means'], before['covars']
    ref.n_features = x.shape[1]
    post = ref.predict_proba(x)
    weight = post.sum(axis=0)[:, None]
    means = post.T @ x / weight
    var = np.maximum(post.T @ x ** 2 / weight - means ** 2, 1e-3)
    np.testing.assert_allclose(after['means'], means, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(after['covars'], var, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(after['startprob'], post[0], rtol=1e-7, atol=1e-12)


def test_em_never_lowers_the_likelihood_with_restarts_and_sequences(rng, m_steps):
    x, _ = piecewise(rng, n_segments=40)
    ParallelBranchHMM(6, 4, n_iter=8, n_init=3, random_state=1).fit(
        x, lengths=[len(x) // 3, len(x) - len(x) // 3])
    assert len(m_steps) == 3 * 5 + 3     # three starts of 5 iterations, the best goes on
    assert_never_decreases(likelihood_path(m_steps))


def test_pinned_em_never_lowers_its_likelihood(rng, m_steps):
    names = ['beat', 'rest', 'wave']
    x, y = piecewise(rng, n_classes=3, n_segments=30)
    ParallelBranchHMM(2, 3, n_iter=6, random_state=0).fit_semi_supervised(
        x, seeds_from_truth(y, names), drop_other=True)
    assert all(penalty is not None for _, _, penalty, _, _ in m_steps)
    assert_never_decreases(likelihood_path(m_steps))


@pytest.fixture(scope='module')
def zeggs_take(zeggs):
    """Return the ZEGGS take's features (read at run time, never committed)."""
    return load_take(Recording(zeggs['wav'], zeggs['bvh']), TrainingSettings())


@pytest.mark.slow
def test_em_never_lowers_the_likelihood_on_the_zeggs_gestures(zeggs_take, m_steps):
    # the model selection's largest candidate (M_g = 40) on its fit part of the take: the fit
    # that dropped by 3,027 nats in its first iteration and stopped there
    x_fit, lengths, _, _ = split_takes(zeggs_take.gesture_x, [len(zeggs_take.gesture_x)])
    ParallelBranchHMM(40, 10, n_iter=4, random_state=0).fit(x_fit, lengths=lengths)
    assert_never_decreases(likelihood_path(m_steps))


@pytest.mark.slow
def test_a_slow_underflow_on_the_zeggs_gestures_loses_no_likelihood(zeggs_take, m_steps):
    # M_g = 3 from EM seed 307626447 on the fit part: a pass rescaled per frame lost 810
    # nats in the 10th E-step (-1686.6 against hmmlearn's -876.2 for the same parameters),
    # no frame more than e^700 off, and the M-step after it lowered the true likelihood
    x_fit, lengths, _, _ = split_takes(zeggs_take.gesture_x, [len(zeggs_take.gesture_x)])
    model = ParallelBranchHMM(3, 10, n_iter=11, random_state=307626447)
    model.fit(x_fit, lengths=lengths)
    path, = likelihood_path(m_steps)            # hmmlearn's, before each M-step and after
    assert_never_decreases([path])
    own = list(model.hmm_.monitor_.history)     # the E-steps' own, before each M-step
    np.testing.assert_allclose(own, path[:len(own)], rtol=1e-9)
    assert model.score(x_fit, lengths) == pytest.approx(path[-1], rel=1e-9)


@pytest.mark.slow
def test_em_never_lowers_the_likelihood_on_the_zeggs_prosody(zeggs_take, m_steps):
    ParallelBranchHMM(n_iter=4, random_state=0).fit(zeggs_take.prosody_x)
    assert_never_decreases(likelihood_path(m_steps))


def hmmlearn_warnings(caplog) -> list:
    """Return the records hmmlearn logged at WARNING or above."""
    return [r for r in caplog.records if r.name.startswith('hmmlearn')
            and r.levelno >= logging.WARNING]


@pytest.mark.slow
def test_training_logs_no_convergence_warning(synthetic_corpus, caplog):
    recordings = find_recordings(synthetic_corpus)[:1]
    with caplog.at_level(logging.WARNING, logger='hmmlearn'):
        for mode in ('unsupervised', 'semi'):
            train(recordings, default_settings(recordings, mode=mode), progress=False)
    assert not hmmlearn_warnings(caplog), caplog.text


@pytest.mark.slow
def test_training_on_zeggs_logs_no_convergence_warning(zeggs, caplog):
    recordings = [Recording(zeggs['wav'], zeggs['bvh'])]
    with caplog.at_level(logging.WARNING, logger='hmmlearn'):
        train(recordings, default_settings(recordings), progress=False)
    assert not hmmlearn_warnings(caplog), caplog.text


@pytest.mark.parametrize('spread', [1.0, 300.0, 3000.0])
def test_log_space_forward_backward_equals_brute_force(rng, spread):
    n_br, n_st = 2, 2
    transmat = initial_transmat(n_br, n_st, 2.0)
    start = np.zeros(n_br * n_st)
    start[::n_st] = 1.0 / n_br
    loglik = rng.normal(-5.0, spread, (6, n_br * n_st))
    lp, post, *_ = _log_forward_backward(start, *split_transmat(transmat, n_br, n_st), n_st,
                                         loglik)
    ref_lp, ref_post = brute_force_posteriors(start, transmat, loglik)
    assert lp == pytest.approx(ref_lp, rel=1e-9)
    np.testing.assert_allclose(post, ref_post, rtol=0, atol=1e-9)


def test_a_path_below_the_float_range_is_not_lost():
    # the only unpinned state of the last frames (state 3) is reached through two
    # transitions of 1e-200: its forward mass (1e-400) underflows in the scaled pass, which
    # then explained those frames by the pinned-out states (-1000 nats each): 1,000s of nats
    # low, the drop that the shipped model's training printed (kernel -107,442 against the
    # reference's -89,027 nats)
    tiny = 1e-200
    p_self = np.array([0.5, 0.5, 1.0 - tiny, 0.5])
    p_adv = np.array([0.5, 0.0, tiny, 0.0])
    p_exit = np.array([[0.5 - tiny, tiny], [0.25, 0.25]])
    transmat = join_transmat(p_self, p_adv, p_exit, 2)
    start = np.array([1.0, 0.0, 0.0, 0.0])
    loglik = np.zeros((5, 4))
    loglik[3:, :3] = -1000.0
    lp, post, *_ = _log_forward_backward(start, p_self, p_adv, p_exit, 2, loglik)
    ref_lp, ref_post = brute_force_posteriors(start, transmat, loglik)
    assert lp == pytest.approx(ref_lp, rel=1e-9)
    np.testing.assert_allclose(post, ref_post, rtol=0, atol=1e-9)
