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


"""Unit selection (eq. 18–21): the lattice Viterbi against exhaustive search."""

import itertools

import numpy as np
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.model.pool import GesturePool
from gesture_synth.synthesis.unit_selection import (CandidateSets, CausalSelector,
                                                    continuity_cost, minmax,
                                                    path_cost, PhraseRequest, select_units,
                                                    UnitWeights)


def random_pool(rng, n_classes=3, per_class=4, n_channels=4, missing=()):
    labels, phrases, rhythms = [], [], []
    for c in range(n_classes):
        if c in missing:
            continue
        for _ in range(per_class):
            n = int(rng.integers(5, 40))
            start = rng.normal(0, 1, n_channels)
            phrases.append(start + np.cumsum(rng.normal(0, 0.05, (n, n_channels)), axis=0))
            r = rng.random(8)
            rhythms.append(r / r.sum())
            labels.append(c)
    names = [f'j{i}' for i in range(n_channels)]
    return GesturePool.from_phrases(names, 30.0, labels, phrases, rhythms)


def random_requests(rng, n, n_classes=3):
    out, t = [], 0.0
    for _ in range(n):
        d = float(rng.uniform(0.3, 2.0))
        r = rng.random(8)
        out.append(PhraseRequest(int(rng.integers(n_classes)), t, d, r / r.sum()))
        t += d
    return out


@pytest.mark.parametrize('alpha,beta', [(0.2, 0.5), (0.3, 0.9), (1.0, 1.0), (0.0, 0.0),
                                        (0.5, 0.5)])
def test_lattice_viterbi_equals_exhaustive_search(rng, alpha, beta):
    for trial in range(6):
        pool = random_pool(rng, per_class=3)
        reqs = random_requests(rng, int(rng.integers(1, 5)))
        cands = CandidateSets(pool, 3)
        start = rng.normal(0, 1, pool.n_channels) if trial % 2 else None
        chosen = select_units(pool, reqs, alpha=alpha, beta=beta, start_pose=start,
                              candidates=cands)
        best = min(path_cost(pool, reqs, combo, alpha=alpha, beta=beta, start_pose=start,
                             candidates=cands)
                   for combo in itertools.product(*[cands(r.label) for r in reqs]))
        got = path_cost(pool, reqs, chosen, alpha=alpha, beta=beta, start_pose=start,
                        candidates=cands)
        assert got == pytest.approx(best, abs=1e-12)
        assert all(pool.labels[u] == r.label for u, r in zip(chosen, reqs))


def test_duration_only_picks_the_closest_duration(rng):
    pool = random_pool(rng, per_class=6)
    reqs = random_requests(rng, 5)
    chosen = select_units(pool, reqs, alpha=0.0, beta=1.0)
    for u, r in zip(chosen, reqs):
        members = pool.members(r.label)
        gaps = np.abs(pool.durations_s[members] - r.duration_s)
        assert abs(pool.durations_s[u] - r.duration_s) == pytest.approx(gaps.min())


def test_causal_selector_matches_viterbi_on_one_phrase(rng):
    pool = random_pool(rng)
    req = random_requests(rng, 1)
    cands = CandidateSets(pool, 3)
    assert CausalSelector(pool, cands).select(req[0]) == select_units(
        pool, req, candidates=cands)[0]


def test_causal_selector_reads_the_weights_of_the_object_it_follows(rng):
    """α, β have one home: a change of the followed object reaches the next selection."""
    pool = random_pool(rng)
    cands = CandidateSets(pool, 3)
    req = random_requests(rng, 2)
    owner = UnitWeights(0.2, 0.5)
    sel = CausalSelector(pool, cands, alpha=0.9, beta=0.9)
    sel.follow(owner)
    assert (sel.alpha, sel.beta) == (0.2, 0.5)
    owner.alpha, owner.beta = 1.0, 0.0
    assert (sel.alpha, sel.beta) == (1.0, 0.0)
    assert sel.select(req[0]) == select_units(pool, req[:1], alpha=1.0, beta=0.0,
                                              candidates=cands)[0]


def test_empty_class_falls_back_with_a_warning(rng):
    pool = random_pool(rng, missing=(1,))
    reqs = [PhraseRequest(1, 0.0, 1.0, np.full(8, 1 / 8))]
    with pytest.warns(UserWarning, match='no phrase in the pool'):
        chosen = select_units(pool, reqs, candidates=CandidateSets(pool, 3))
    assert pool.labels[chosen[0]] in (0, 2)


def test_bad_weights_are_refused(rng):
    pool = random_pool(rng)
    with pytest.raises(ParameterError, match='alpha'):
        select_units(pool, random_requests(rng, 2), alpha=1.5)


def test_minmax_of_constant_is_zero():
    np.testing.assert_array_equal(minmax(np.full(4, 3.0)), np.zeros(4))
    np.testing.assert_allclose(minmax(np.array([1.0, 3.0, 2.0])), [0.0, 1.0, 0.5], atol=0)


def _hand_lattice():
    """Two decoded phrases, two pool phrases per class, one channel, fps 10 (durations n/10).

    class 0: A = 10 frames (1.0 s), pose 0.0 -> 0.4, rhythm [1, 0]
             B = 20 frames (2.0 s), pose 0.0 -> 1.0, rhythm [0, 1]
    class 1: C =  5 frames (0.5 s), pose 1.0 -> 1.0, rhythm [0, 1]
             D =  8 frames (0.8 s), pose 0.5 -> 0.5, rhythm [1, 0]
    request 1: class 0, 1.2 s, rhythm [1, 0];  request 2: class 1, 0.5 s, rhythm [0, 1]
    """
    phrases = [np.linspace(0.0, 0.4, 10)[:, None], np.linspace(0.0, 1.0, 20)[:, None],
               np.full((5, 1), 1.0), np.full((8, 1), 0.5)]
    rhythms = [[1.0, 0.0], [0.0, 1.0], [0.0, 1.0], [1.0, 0.0]]
    pool = GesturePool.from_phrases(['j0'], 10.0, [0, 0, 1, 1], phrases, rhythms)
    reqs = [PhraseRequest(0, 0.0, 1.2, np.array([1.0, 0.0])),
            PhraseRequest(1, 1.2, 0.5, np.array([0.0, 1.0]))]
    return pool, reqs


A, B, C, D = 0, 1, 2, 3


@pytest.mark.parametrize('alpha, beta, costs, best', [
    # Eq. 19-20, min-max normalised over each request's candidates:
    #   request 1: D_kappa A |1.0-1.2| = 0.2, B 0.8 -> A 0, B 1;
    #              D_r     A 0, B sqrt(2)          -> A 0, B 1
    #   request 2: D_kappa C 0, D 0.3 -> C 0, D 1;  D_r C 0, D sqrt(2) -> C 0, D 1
    # Eq. 18 (end pose of the first -> start pose of the second), normalised over all four
    # pairs: A->C 0.6, A->D 0.1, B->C 0.0, B->D 0.5 -> 1, 1/6, 0, 5/6.
    # Eq. 21: D = ba D_w + b(1-a) D_kappa + (1-b) D_r.
    # (a, b) = (0.8, 0.9): weights 0.72, 0.18, 0.10; unary A 0, B 0.28, C 0, D 0.28
    #   A,C = 0.72   A,D = 0.12 + 0.28 = 0.40   B,C = 0.28   B,D = 0.28 + 0.60 + 0.28 = 1.16
    #   -> B, C, although A is the cheaper first phrase (a greedy choice gives A, D).
    (0.8, 0.9, {(A, C): 0.72, (A, D): 0.40, (B, C): 0.28, (B, D): 1.16}, (B, C)),
    # (a, b) = (0.2, 0.5), the paper's: weights 0.1, 0.4, 0.5; unary A 0, B 0.9, C 0, D 0.9
    #   A,C = 0.1   A,D = 1/60 + 0.9   B,C = 0.9   B,D = 0.9 + 0.5/6 + 0.9
    (0.2, 0.5, {(A, C): 0.1, (A, D): 0.9 + 1 / 60, (B, C): 0.9, (B, D): 1.8 + 0.5 / 6},
     (A, C)),
    # (a, b) = (1, 1): continuity alone: A,C 1, A,D 1/6, B,C 0, B,D 5/6
    (1.0, 1.0, {(A, C): 1.0, (A, D): 1 / 6, (B, C): 0.0, (B, D): 5 / 6}, (B, C)),
])
def test_two_phrase_lattice_worked_by_hand(alpha, beta, costs, best):
    pool, reqs = _hand_lattice()
    chosen = select_units(pool, reqs, alpha=alpha, beta=beta)
    assert tuple(int(u) for u in chosen) == best
    for path, cost in costs.items():
        assert path_cost(pool, reqs, path, alpha=alpha, beta=beta) == pytest.approx(
            cost, abs=1e-12), path


def _with_levels(pool, levels):
    """Return the same pool with these recorded speech levels [dB]."""
    return GesturePool(pool.channel_names, pool.fps, pool.labels, pool.offsets, pool.frames,
                       pool.rhythm, levels)


@pytest.mark.parametrize('share', [0.0, 0.5, 1.0])
def test_level_share_lattice_equals_exhaustive_search(rng, share):
    for trial in range(6):
        base = random_pool(rng, per_class=3)
        pool = _with_levels(base, rng.uniform(-30, 0, len(base)))
        reqs = [PhraseRequest(r.label, r.start_s, r.duration_s, r.rhythm,
                              float(rng.uniform(-30, 0))) for r in
                random_requests(rng, int(rng.integers(1, 5)))]
        cands = CandidateSets(pool, 3)
        chosen = select_units(pool, reqs, candidates=cands, level_share=share)
        best = min(path_cost(pool, reqs, combo, candidates=cands, level_share=share)
                   for combo in itertools.product(*[cands(r.label) for r in reqs]))
        assert path_cost(pool, reqs, chosen, candidates=cands,
                         level_share=share) == pytest.approx(best, abs=1e-12)


def test_level_match_worked_by_hand():
    """β = 0 and λ = 1: the candidate recorded with the nearest speech level wins.

    The hand lattice's request 1 (rhythm [1, 0]) prefers A by rhythm; B was recorded with
    speech at −3 dB, A at −20 dB, the request's speech is at −5 dB: the level gaps are
    A 15, B 2 dB, so λ = 1 picks B, λ = 0 A, and λ = 0.5 scores A 0.5 (rhythm 0, level 1)
    against B 0.5 (rhythm 1, level 0): a tie, which the first candidate wins.
    """
    pool, reqs = _hand_lattice()
    pool = _with_levels(pool, [-20.0, -3.0, -10.0, -10.0])
    req = [PhraseRequest(0, 0.0, 1.2, np.array([1.0, 0.0]), -5.0)]
    for share, unit in ((0.0, A), (1.0, B), (0.5, A)):
        assert int(select_units(pool, req, alpha=0.0, beta=0.0, level_share=share)[0]) == unit
        assert path_cost(pool, req, [B], alpha=0.0, beta=0.0, level_share=share) == \
            pytest.approx(1.0 - share, abs=1e-12)


def test_unknown_levels_leave_the_choice_to_eq_21(rng):
    """A pool without recorded levels (an old model file) or a request without a level."""
    for _ in range(5):
        pool = random_pool(rng, per_class=5)
        reqs = random_requests(rng, 6)
        plain = select_units(pool, reqs)
        unknown = _with_levels(pool, np.full(len(pool), np.nan))
        np.testing.assert_array_equal(select_units(unknown, reqs, level_share=0.5), plain)
        known = _with_levels(pool, rng.uniform(-30, 0, len(pool)))
        np.testing.assert_array_equal(select_units(known, reqs, level_share=0.5), plain)


def test_causal_selector_reads_the_level_share(rng):
    pool = _with_levels(random_pool(rng), rng.uniform(-30, 0, 12))
    cands = CandidateSets(pool, 3)
    req = PhraseRequest(1, 0.0, 1.0, np.full(8, 1 / 8), -4.0)
    owner = UnitWeights(0.2, 0.0, 1.0)
    sel = CausalSelector(pool, cands, weights=owner)
    assert sel.select(req) == select_units(pool, [req], beta=0.0, level_share=1.0,
                                           candidates=cands)[0]
    members = pool.members(1)
    assert sel.select(req) == members[np.argmin(np.abs(pool.speech_level[members] + 4.0))]


def test_bad_level_share_is_refused(rng):
    with pytest.raises(ParameterError, match='level_share'):
        select_units(random_pool(rng), random_requests(rng, 2), level_share=1.5)


def reference_select_units(pool, requests, alpha, beta, start_pose, candidates):
    """select_units as it was before its eq. 18 matrices were shared per pair of classes."""
    from gesture_synth.synthesis.unit_selection import continuity_cost, unary_cost
    sets = [candidates(r.label) for r in requests]
    cost = unary_cost(pool, requests[0], sets[0], alpha, beta)
    if start_pose is not None:
        cost = cost + beta * alpha * minmax(
            continuity_cost(np.asarray(start_pose)[None, :], pool.first_pose[sets[0]])[0])
    back = []
    for k in range(1, len(requests)):
        step = beta * alpha * minmax(continuity_cost(pool.last_pose[sets[k - 1]],
                                                     pool.first_pose[sets[k]]))
        total = cost[:, None] + step
        back.append(np.argmin(total, axis=0))
        cost = total[back[-1], np.arange(len(sets[k]))] + unary_cost(
            pool, requests[k], sets[k], alpha, beta)
    path = [int(np.argmin(cost))]
    for ptr in reversed(back):
        path.append(int(ptr[path[-1]]))
    path.reverse()
    return np.array([sets[k][j] for k, j in enumerate(path)], dtype=np.int64)


def test_shared_continuity_matrices_choose_what_the_per_phrase_ones_did(rng):
    for trial in range(8):
        pool = random_pool(rng, n_classes=3, per_class=int(rng.integers(2, 7)), n_channels=12)
        reqs = random_requests(rng, int(rng.integers(2, 60)))
        cands = CandidateSets(pool, 3)
        start = rng.normal(0, 1, pool.n_channels) if trial % 2 else None
        np.testing.assert_array_equal(
            select_units(pool, reqs, start_pose=start, candidates=cands),
            reference_select_units(pool, reqs, 0.2, 0.5, start, cands))


def test_a_large_class_keeps_its_best_candidates_and_the_lattice_is_exact_on_them(
        rng, monkeypatch):
    # oracle: exhaustive search over each request's `keep` candidates of lowest eq. 19-20
    # cost, eq. 18 normalised over the kept ones (a lattice of them, searched by brute force)
    from gesture_synth.synthesis import unit_selection as us
    keep = 3
    monkeypatch.setattr(us, 'MAX_CANDIDATES', 5)
    monkeypatch.setattr(us, 'KEPT_CANDIDATES', keep)
    for trial in range(6):
        pool = random_pool(rng, per_class=6)
        reqs = random_requests(rng, int(rng.integers(2, 5)))
        cands = CandidateSets(pool, 3)
        unary = [us.unary_cost(pool, r, cands(r.label), 0.2, 0.5) for r in reqs]
        kept = [cands(r.label)[np.sort(np.argsort(u, kind='stable')[:keep])]
                for r, u in zip(reqs, unary)]
        kept_u = [u[np.sort(np.argsort(u, kind='stable')[:keep])] for u in unary]

        def cost(combo):
            idx = [int(np.flatnonzero(s == c)[0]) for s, c in zip(kept, combo)]
            total = sum(u[j] for u, j in zip(kept_u, idx))
            for k in range(1, len(combo)):
                step = minmax(us.continuity_cost(pool.last_pose[kept[k - 1]],
                                                 pool.first_pose[kept[k]]))
                total += 0.2 * 0.5 * step[idx[k - 1], idx[k]]
            return total
        chosen = select_units(pool, reqs, candidates=cands)
        assert all(c in s for c, s in zip(chosen, kept))
        assert cost(chosen) == pytest.approx(min(cost(c) for c in itertools.product(*kept)),
                                             abs=1e-12)


def test_prune_leaves_a_small_class_alone():
    from gesture_synth.synthesis.unit_selection import prune
    c, u = np.arange(5), np.array([0.5, 0.1, 0.9, 0.1, 0.3])
    assert prune(c, u, 5)[0] is c
    np.testing.assert_array_equal(prune(c, u, 3)[0], [1, 3, 4])
    np.testing.assert_array_equal(prune(c, u, 3)[1], [0.1, 0.1, 0.3])


def test_rhythm_distance_and_minmax_are_the_numpy_forms_to_the_bit(rng):
    rhythm, request = rng.random((40, 5)), rng.random(5)
    gap = rhythm - request[None, :]
    np.testing.assert_array_equal(np.sqrt(np.add.reduce(gap * gap, axis=1)),
                                  np.linalg.norm(rhythm - request[None, :], axis=1))
    x = rng.normal(size=17)
    np.testing.assert_array_equal(minmax(x), (x - x.min()) / (x.max() - x.min()))
    assert minmax(np.zeros(0)).shape == (0,) and not minmax(np.ones(3)).any()


def _old_causal_cost(pool, cands, request, prev_end, alpha, beta):
    """Return the causal selector's cost as computed at each request (the reference form)."""
    cset = cands(request.label)
    d_kappa = np.abs(pool.durations_s[cset] - request.duration_s)
    gap = pool.rhythm[cset] - np.asarray(request.rhythm)[None, :]
    speech = minmax(np.sqrt(np.add.reduce(gap * gap, axis=1)))
    cost = beta * (1 - alpha) * minmax(d_kappa) + (1 - beta) * speech
    if prev_end is not None:
        cost = cost + beta * alpha * minmax(
            continuity_cost(prev_end[None, :], pool.opening_poses(cset))[0])
    return cost


@pytest.mark.parametrize('alpha,beta', [(0.2, 0.5), (0.3, 0.9), (1.0, 1.0), (0.0, 0.5)])
def test_causal_costs_with_kept_tables_are_the_per_request_ones_to_the_bit(rng, alpha, beta):
    """Per-class arrays and eq. 18 tables kept give the costs and choices computed anew."""
    for trial in range(4):
        pool = random_pool(rng, per_class=int(rng.integers(1, 12)), n_channels=12)
        cands = CandidateSets(pool, 3)
        start = rng.normal(0, 1, pool.n_channels) if trial % 2 else None
        sel = CausalSelector(pool, cands, alpha=alpha, beta=beta, start_pose=start)
        prev = start
        for req in random_requests(rng, 40):
            want = _old_causal_cost(pool, cands, req, prev, alpha, beta)
            assert np.array_equal(sel.costs(req), want)
            idx = sel.select(req)
            assert idx == int(cands(req.label)[np.argmin(want)])
            prev = pool.closing_poses(idx)


def test_continuity_table_rows_are_minmax_of_eq18_from_each_phrase(rng):
    pool = random_pool(rng, per_class=9, n_channels=12)
    cands = CandidateSets(pool, 3)
    for label in range(3):
        table = cands.continuity(label)
        opening = pool.opening_poses(cands(label))
        assert table.shape == (len(pool), len(opening))
        for i in range(len(pool)):
            row = minmax(continuity_cost(pool.closing_poses(i)[None, :], opening)[0])
            assert np.array_equal(table[i], row)


def test_minmax_rows_is_minmax_of_each_row():
    from gesture_synth.synthesis.unit_selection import minmax_rows
    rng = np.random.default_rng(3)
    x = rng.standard_normal((30, 17))
    x[4] = 2.5                                          # a constant row: zeros
    x[7, :3] = np.nan
    got = minmax_rows(x)
    for i in range(len(x)):
        assert np.array_equal(got[i], minmax(x[i]), equal_nan=True)


def test_a_pool_too_large_to_tabulate_is_scored_per_request(rng, monkeypatch):
    from gesture_synth.synthesis import unit_selection
    monkeypatch.setattr(unit_selection, 'MAX_CONTINUITY_TABLE', 10)
    pool = random_pool(rng, per_class=5, n_channels=12)
    cands = CandidateSets(pool, 3)
    sel = CausalSelector(pool, cands)
    assert cands.continuity(0) is None
    prev = None
    for req in random_requests(rng, 10):
        want = _old_causal_cost(pool, cands, req, prev, sel.alpha, sel.beta)
        assert np.array_equal(sel.costs(req), want)
        prev = pool.closing_poses(sel.select(req))
