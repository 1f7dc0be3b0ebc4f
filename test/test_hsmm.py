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

"""Tests of the HSMM (eq. 9–17): brute force, hand-worked counts, recovery from samples."""

import itertools
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gesture_synth.errors import DecodingError, ParameterError
from gesture_synth.model.hsmm import HSMM


def random_model(rng, m, k, d, sparsity=0.0, emission_weight=1.0):
    """Return a random HSMM; with sparsity > 0 about that fraction of entries is zeroed."""
    def pmf(shape):
        x = rng.random(shape)
        if sparsity:
            x *= rng.random(shape) >= sparsity
            flat = x.reshape(-1, shape[-1])
            for row in flat:
                if row.sum() == 0:
                    row[rng.integers(shape[-1])] = 1.0
        return x / x.sum(axis=-1, keepdims=True)
    return HSMM(pmf((m,)), pmf((m, m)), pmf((m, k)), pmf((m, d)),
                emission_weight=emission_weight)


def compositions(T, d):
    """Every way to cut T frames into parts of 1..d frames."""
    if T == 0:
        yield ()
        return
    for n in range(1, min(d, T) + 1):
        for rest in compositions(T - n, d):
            yield (n,) + rest


def brute_force(h, labels, right_censored=False):
    """Score every segmentation by direct products of probabilities (no logs of cumsums).

    The emission term of each frame is B[s, x] ** w, w = h.emission_weight (eq. 17 with the
    weight that every trained model carries; w = 1 is the plain HSMM).
    """
    scores = {}
    for parts in compositions(len(labels), h.d_max):
        for states in itertools.product(range(h.n_states), repeat=len(parts)):
            p, start = h.pi[states[0]], 0
            for i, (s, n) in enumerate(zip(states, parts)):
                if i:
                    p *= h.A[states[i - 1], s]
                last = i == len(parts) - 1
                p *= h.D[s, n - 1:].sum() if (last and right_censored) else h.D[s, n - 1]
                for x in labels[start:start + n]:
                    p *= h.B[s, x] ** h.emission_weight
                start += n
            segs, start = [], 0
            for s, n in zip(states, parts):
                segs.append((s, start, n))
                start += n
            scores[tuple(segs)] = math.log(p) if p > 0 else -math.inf
    return scores


@pytest.mark.parametrize('right_censored', [False, True])
@pytest.mark.parametrize('sparsity', [0.0, 0.4])
@pytest.mark.parametrize('weight', [1.0, 0.35, 2.5])
def test_decode_equals_brute_force(rng, right_censored, sparsity, weight):
    n_checked = n_unique = 0
    for _ in range(25):
        m, k, d = int(rng.integers(1, 4)), int(rng.integers(2, 4)), int(rng.integers(1, 5))
        h = random_model(rng, m, k, d, sparsity, emission_weight=weight)
        T = int(rng.integers(1, 8))
        labels = rng.integers(0, k, size=T)
        scores = brute_force(h, labels, right_censored)
        ranked = sorted(scores.values(), reverse=True)
        if ranked[0] == -math.inf:
            with pytest.raises(DecodingError, match='No gesture phrase sequence'):
                h.decode(labels, right_censored=right_censored)
            continue
        segs, ll = h.decode(labels, right_censored=right_censored)
        assert_allclose(ll, ranked[0], rtol=0, atol=1e-9)
        assert_allclose(h.log_likelihood(labels, segs, right_censored=right_censored), ll,
                        rtol=0, atol=1e-9)
        n_checked += 1
        if len(ranked) == 1 or ranked[0] - ranked[1] > 1e-9:
            best = max(scores, key=scores.get)
            assert [tuple(s) for s in segs] == list(best)
            n_unique += 1
    assert n_checked >= 10 and n_unique >= 5


def test_first_segment_duration_counts():
    # Two states that emit the same label; state 0 likes 1 frame, state 1 likes 3 frames.
    # The paper's ψ_1 = log π b would ignore d for the first phrase; here it counts.
    h = HSMM([0.5, 0.5], [[0.0, 1.0], [1.0, 0.0]], [[1.0], [1.0]],
             [[0.9, 0.05, 0.05], [0.05, 0.05, 0.9]])
    segs, ll = h.decode([0, 0, 0])
    assert segs == [(1, 0, 3)]
    assert_allclose(ll, math.log(0.5 * 0.9), rtol=0, atol=1e-12)


def test_unexplainable_input_raises():
    h = HSMM([1.0, 0.0], [[0.0, 1.0], [1.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]], [[0.5, 0.5]] * 2)
    with pytest.raises(DecodingError, match='No gesture phrase sequence'):
        h.decode([0, 1, 0])
    # durations: only 1 or 2 frames, and no transition out of state 0
    h2 = HSMM([1.0, 0.0], [[0.0, 0.0], [1.0, 0.0]], [[1.0], [1.0]], [[0.5, 0.5]] * 2)
    with pytest.raises(DecodingError, match='right_censored'):
        h2.decode([0, 0, 0])
    assert h2.decode([0, 0], right_censored=True)[0] == [(0, 0, 2)]


def test_parameter_validation():
    good = dict(pi=[1.0], A=[[1.0]], B=[[0.5, 0.5]], D=[[1.0]])
    with pytest.raises(ParameterError, match='rows must sum to 1'):
        HSMM(**{**good, 'B': [[0.5, 0.6]]})
    with pytest.raises(ParameterError, match='square'):
        HSMM(**{**good, 'A': [[1.0, 0.0]]})
    with pytest.raises(ParameterError, match='rows but pi has'):
        HSMM(**{**good, 'D': [[1.0], [1.0]]})
    with pytest.raises(ParameterError, match='finite probabilities'):
        HSMM(**{**good, 'pi': [np.nan]})
    h = HSMM(**good)
    with pytest.raises(ParameterError, match=r'labels must lie in \[0, 2\)'):
        h.decode([0, 2])
    with pytest.raises(ParameterError, match='1-D'):
        h.decode([[0]])
    with pytest.raises(ParameterError, match='tile'):
        h.log_likelihood([0, 0], [(0, 0, 1)])


def test_dict_round_trip(rng):
    h = random_model(rng, 3, 4, 5)
    d = h.to_dict()
    assert set(d) == {'pi', 'A', 'B', 'D', 'emission_weight'}
    assert all(isinstance(v, np.ndarray) and v.dtype == np.float64 for v in d.values())
    h2 = HSMM.from_dict(d)
    labels = rng.integers(0, 4, size=30)
    assert h2.decode(labels) == h.decode(labels)
    with pytest.raises(ParameterError, match='lack'):
        HSMM.from_dict({'pi': d['pi']})


def test_emission_weight_scales_the_emission_term(rng):
    h = random_model(rng, 3, 4, 6)
    w = HSMM(h.pi, h.A, h.B, h.D, emission_weight=0.3)
    labels = rng.integers(0, 4, size=12)
    segs, _ = h.decode(labels)
    log_b = sum(np.log(h.B[s, labels[a:a + n]]).sum() for s, a, n in segs)
    assert w.log_likelihood(labels, segs) == pytest.approx(
        h.log_likelihood(labels, segs) - 0.7 * log_b, abs=1e-9)
    wsegs, wll = w.decode(labels)
    assert wll == pytest.approx(w.log_likelihood(labels, wsegs), abs=1e-9)
    assert wll >= w.log_likelihood(labels, segs) - 1e-9
    with pytest.raises(ParameterError, match='emission_weight'):
        HSMM(h.pi, h.A, h.B, h.D, emission_weight=0)


# ---------------------------------------------------------------- estimation, eq. 13–16

HAND = [
    # utterance 1: phrases 0 (2 frames), 1 (3), 0 (1); labels per frame
    ([(0, 0, 2), (1, 2, 3), (0, 5, 1)], np.array([0, 1, 2, 2, 1, 0])),
    # utterance 2: phrases 1 (2), 1 (1); a trailing frame outside any phrase
    ([(1, 0, 2), (1, 2, 1)], np.array([2, 2, 0, 1])),
]


def test_estimate_hand_counts():
    h = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=3, smoothing=0)
    # first phrases: 0 once, 1 once
    assert_allclose(h.pi, [0.5, 0.5], rtol=0, atol=1e-12)
    # pairs: 0->1, 1->0 (utt 1), 1->1 (utt 2); row 0: {1: 1}, row 1: {0: 1, 1: 1}
    assert_allclose(h.A, [[0.0, 1.0], [0.5, 0.5]], rtol=0, atol=1e-12)
    # frames of state 0: labels 0,1 (phrase 1) and 0 (phrase 3) -> [2, 1, 0] / 3
    # frames of state 1: 2,2,1 (utt 1), 2,2 and 0 (utt 2) -> [1, 1, 4] / 6
    assert_allclose(h.B, [[2 / 3, 1 / 3, 0.0], [1 / 6, 1 / 6, 4 / 6]], rtol=0, atol=1e-12)
    # durations: state 0: 2, 1 -> [1, 1, 0] / 2; state 1: 3, 2, 1 -> [1, 1, 1] / 3
    assert_allclose(h.D, [[0.5, 0.5, 0.0], [1 / 3, 1 / 3, 1 / 3]], rtol=0, atol=1e-12)


def test_estimate_smoothing_and_options():
    h = HSMM.estimate(HAND, n_states=3, n_labels=4, d_max=3, smoothing=0.5)
    for arr in (h.pi, h.A, h.B, h.D):
        assert np.all(arr > 0)
    # additive pseudo-counts of 0.5: pi = (1.5, 1.5, 0.5) / 3.5
    assert_allclose(h.pi, [1.5 / 3.5, 1.5 / 3.5, 0.5 / 3.5], rtol=0, atol=1e-12)
    # B row 0 over 4 labels: counts [2, 1, 0, 0] + 0.5 -> [2.5, 1.5, .5, .5] / 5
    assert_allclose(h.B[0], [0.5, 0.3, 0.1, 0.1], rtol=0, atol=1e-12)
    with pytest.warns(UserWarning, match='same-class neighbour'):
        h2 = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=3, smoothing=0,
                           self_transitions=False)
    assert_allclose(h2.A, [[0.0, 1.0], [1.0, 0.0]], rtol=0, atol=1e-12)
    with pytest.warns(UserWarning, match='clipped to d_max'):
        h3 = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=2, smoothing=0)
    assert_allclose(h3.D[1], [1 / 3, 2 / 3], rtol=0, atol=1e-12)


def test_estimate_phrase_emissions_by_hand():
    # each phrase adds its own label distribution, whatever its length:
    # state 0: phrases (0, 1) and (0,) -> [1/2, 1/2, 0] + [1, 0, 0] = [3/2, 1/2, 0] over 2
    # state 1: (2, 2, 1), (2, 2) and (0,) -> [0, 1/3, 2/3] + [0, 0, 1] + [1, 0, 0] over 3
    h = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=3, smoothing=0,
                      emission_unit='phrase')
    assert_allclose(h.B, [[3 / 4, 1 / 4, 0.0], [1 / 3, 1 / 9, 5 / 9]], rtol=0, atol=1e-12)
    frames = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=3, smoothing=0)
    for arr in ('pi', 'A', 'D'):                 # only B changes
        assert_allclose(getattr(h, arr), getattr(frames, arr), rtol=0, atol=0)
    # smoothing: α phrases of a uniform distribution per row, α/K per cell
    s = HSMM.estimate(HAND, n_states=2, n_labels=3, d_max=3, smoothing=1.5,
                      emission_unit='phrase')
    assert_allclose(s.B[0], (np.array([1.5, 0.5, 0.0]) + 0.5) / 3.5, rtol=0, atol=1e-12)


def test_a_long_phrase_weighs_as_much_as_a_short_one_per_phrase():
    # class 0: one 40-frame phrase of label 0, one 2-frame phrase of label 1
    seqs = [([(0, 0, 40), (0, 40, 2)], np.array([0] * 40 + [1] * 2))]
    by_frame = HSMM.estimate(seqs, n_states=1, n_labels=2, smoothing=0)
    by_phrase = HSMM.estimate(seqs, n_states=1, n_labels=2, smoothing=0,
                              emission_unit='phrase')
    assert_allclose(by_frame.B[0], [40 / 42, 2 / 42], rtol=0, atol=1e-12)
    assert_allclose(by_phrase.B[0], [0.5, 0.5], rtol=0, atol=1e-12)


def test_estimate_validation():
    with pytest.raises(ParameterError, match=r'labels must lie in \[0, 2\)'):
        HSMM.estimate(HAND, n_states=2, n_labels=2, d_max=3)
    with pytest.raises(ParameterError, match=r'states must lie in \[0, 1\)'):
        HSMM.estimate(HAND, n_states=1, n_labels=3, d_max=3)
    with pytest.raises(ParameterError, match='overlap'):
        HSMM.estimate([([(0, 0, 2), (0, 1, 2)], np.zeros(4, int))], n_states=1, n_labels=1)
    with pytest.raises(ParameterError, match='only 3 labels'):
        HSMM.estimate([([(0, 0, 4)], np.zeros(3, int))], n_states=1, n_labels=1)
    with pytest.raises(ParameterError, match='smoothing'):
        HSMM.estimate(HAND, n_states=2, n_labels=3, smoothing=-1)
    with pytest.raises(ParameterError, match='empty'):
        HSMM.estimate([], n_states=2, n_labels=3)
    with pytest.raises(ParameterError, match="emission_unit='word'"):
        HSMM.estimate(HAND, n_states=2, n_labels=3, emission_unit='word')
    with pytest.raises(ParameterError, match='list of'):
        HSMM.estimate(3, n_states=2, n_labels=3)


@pytest.mark.slow
def test_recovery_from_samples(rng):
    d_max = 30
    n = np.arange(1, d_max + 1)
    D = np.stack([np.exp(-0.5 * ((n - mu) / sd) ** 2) for mu, sd in ((5, 1.5), (12, 3), (20, 4))])
    D /= D.sum(axis=1, keepdims=True)
    A = np.array([[0.0, 0.7, 0.3], [0.4, 0.1, 0.5], [0.6, 0.4, 0.0]])
    B = np.array([[0.7, 0.1, 0.1, 0.1], [0.1, 0.6, 0.2, 0.1], [0.1, 0.1, 0.2, 0.6]])
    truth = HSMM([0.2, 0.5, 0.3], A, B, D)
    data = [truth.sample(30, rng) for _ in range(200)]
    h = HSMM.estimate(data, n_states=3, n_labels=4, d_max=d_max, smoothing=1.0,
                      duration_bandwidth=0.5)
    assert np.mean(np.abs(h.A - A)) < 0.02
    assert np.mean(np.abs(h.B - B)) < 0.01
    assert np.max(0.5 * np.abs(h.D - D).sum(axis=1)) < 0.08      # total variation
    assert_allclose((h.D * n).sum(axis=1), (D * n).sum(axis=1), rtol=0.03)
    # decoding a fresh sample with the estimate finds the true phrases mostly
    segs, labels = truth.sample(40, rng)
    dec, _ = h.decode(labels)
    true_frames = np.concatenate([[s] * k for s, _, k in segs])
    dec_frames = np.concatenate([[s] * k for s, _, k in dec])
    assert np.mean(true_frames == dec_frames) > 0.8


def full_scan_loglik(h, labels):
    """Eq. 17's best log-likelihood by scanning every start of every frame (numpy, no pruning)."""
    labels = np.asarray(labels)
    T, M, D = len(labels), h.n_states, h.d_max
    with np.errstate(divide='ignore'):
        log_b, log_d = np.log(h.B) * h.emission_weight, np.log(h.D)
        log_a, log_pi = np.log(h.A), np.log(h.pi)
    frame_b = log_b[:, labels].T                                                  # [T, M]
    zeros = np.vstack([np.zeros(M), np.cumsum(np.isinf(frame_b), axis=0)])       # [T+1, M]
    finite_b = np.where(np.isinf(frame_b), 0.0, frame_b)
    emitted = np.vstack([np.zeros(M), np.cumsum(finite_b, axis=0)])
    entering = np.full((T + 1, M), -np.inf)
    entering[0] = log_pi
    psi = np.full((T + 1, M), -np.inf)
    for t in range(1, T + 1):
        s = np.arange(max(0, t - D), t)
        score = entering[s] + (emitted[t] - emitted[s]) + log_d[:, t - s - 1].T
        score[zeros[t] > zeros[s]] = -np.inf        # a frame of zero probability inside
        psi[t] = score.max(axis=0)
        entering[t] = (psi[t][:, None] + log_a).max(axis=0)
    return psi[T].max()


@pytest.mark.parametrize('d', [100, 250])
def test_pruned_scan_gives_the_full_scans_path(rng, d):
    # the offline decoder skips the blocks of starts bounded below the best (issue 22); with
    # phrases of many blocks it must still find eq. 17's best score and, ties included, the
    # path of the incremental decoder, whose scan skips nothing
    from gesture_synth.model.hsmm_incremental import IncrementalDecoder
    for trial in range(4):
        h = random_model(rng, int(rng.integers(2, 6)), 6, d, sparsity=0.3 * (trial % 2),
                         emission_weight=(1.0, 0.35)[trial // 2])
        _, labels = h.sample(200, rng)             # 10-25 k frames
        segs, ll = h.decode(labels)
        assert_allclose(ll, full_scan_loglik(h, labels), rtol=1e-12)
        dec = IncrementalDecoder(h, 10 ** 9)
        assert [s for x in labels for s in dec.push(x)] + dec.flush() == segs
    flat = HSMM(np.full(3, 1 / 3), np.full((3, 3), 1 / 3), np.full((3, 4), 1 / 4),
                np.full((3, d), 1 / d))                   # every segmentation of n parts ties
    labels = rng.integers(0, 4, size=3 * d)
    dec = IncrementalDecoder(flat, 10 ** 9)
    assert [s for x in labels for s in dec.push(x)] + dec.flush() == flat.decode(labels)[0]
