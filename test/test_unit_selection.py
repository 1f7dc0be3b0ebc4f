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
from gesture_synth.pool import GesturePool
from gesture_synth.unit_selection import (CandidateSets, CausalSelector, minmax, path_cost,
                                          PhraseRequest, select_units)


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
