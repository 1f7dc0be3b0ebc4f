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

"""Tests of the incremental HSMM decoder: equal to offline at unbounded lag, lag bound, memory."""

import tracemalloc

import numpy as np
import pytest

from gesture_synth.errors import DecodingError, ParameterError
from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.hsmm_incremental import IncrementalDecoder
from test_hsmm import brute_force, random_model


def run(dec, labels, lag=None):
    """Push every label; check tiling and the lag bound as we go; return all phrases."""
    out, history = [], []
    for i, x in enumerate(labels):
        new = dec.push(x)
        for seg in new:
            assert seg[1] == (out[-1][1] + out[-1][2] if out else 0)     # no gap, no overlap
            assert seg[2] >= 1
            out.append(seg)
        history.append(list(out))
        if lag is not None and not dec._dead:
            assert dec.committed_frames >= i + 1 - lag
        assert dec.committed_frames == sum(s[2] for s in out)
    out += dec.flush()
    # committed output never changes: every earlier snapshot is a prefix of the final list
    for snap in history[::max(1, len(history) // 20)]:
        assert out[:len(snap)] == snap
    assert sum(s[2] for s in out) == len(labels)
    return out


@pytest.mark.parametrize('right_censored', [False, True])
@pytest.mark.parametrize('weight', [0.35, 2.5])
def test_emission_weighted_stream_finds_the_brute_force_best_path(rng, right_censored, weight):
    """With w ≠ 1 (every trained model's case) and an unbounded lag: a brute-force best path."""
    n_cases = 0
    for trial in range(25):
        m, k, d = int(rng.integers(1, 4)), int(rng.integers(2, 4)), int(rng.integers(1, 5))
        h = random_model(rng, m, k, d, sparsity=0.3 if trial % 2 else 0.0,
                         emission_weight=weight)
        labels = rng.integers(0, k, size=int(rng.integers(1, 8)))
        scores = brute_force(h, labels, right_censored)
        best = max(scores.values())
        if best == -np.inf:
            with pytest.raises(DecodingError):
                run(IncrementalDecoder(h, len(labels), right_censored=right_censored), labels)
            continue
        dec = IncrementalDecoder(h, len(labels), right_censored=right_censored)
        path = tuple(tuple(int(v) for v in s) for s in run(dec, labels))
        assert scores[path] == pytest.approx(best, abs=1e-9)
        n_cases += 1
    assert n_cases >= 10


@pytest.mark.parametrize('right_censored', [False, True])
def test_unbounded_lag_equals_offline(rng, right_censored):
    n_cases = 0
    for trial in range(30):
        m, k, d = int(rng.integers(1, 6)), int(rng.integers(2, 6)), int(rng.integers(1, 40))
        h = random_model(rng, m, k, d, sparsity=0.3 if trial % 2 else 0.0)
        _, labels = h.sample(int(rng.integers(5, 60)), rng)
        try:
            offline, _ = h.decode(labels, right_censored=right_censored)
        except DecodingError:
            with pytest.raises(DecodingError):
                run(IncrementalDecoder(h, len(labels), right_censored=right_censored), labels)
            continue
        dec = IncrementalDecoder(h, len(labels), right_censored=right_censored)
        assert run(dec, labels) == offline
        n_cases += 1
    assert n_cases >= 15


def test_long_stream_equals_offline_and_commits_early(rng):
    h = random_model(rng, 5, 8, 60)
    _, labels = h.sample(400, rng)
    offline, _ = h.decode(labels)
    dec = IncrementalDecoder(h, 10 ** 9)
    n_early = 0
    for x in labels:
        n_early += len(dec.push(x))
    assert n_early + len(dec.flush()) == len(offline)
    assert n_early > 0.5 * len(offline)        # survivor convergence commits most phrases
    dec = IncrementalDecoder(h, 10 ** 9)
    assert run(dec, labels) == offline


@pytest.mark.parametrize('lag', [0, 1, 7, 30, 200])
def test_lag_bound_respected(rng, lag):
    for trial in range(6):
        h = random_model(rng, 4, 5, 50, sparsity=0.2 if trial % 2 else 0.0)
        _, labels = h.sample(30, rng)
        try:
            out = run(IncrementalDecoder(h, lag), labels, lag=lag)
        except DecodingError as err:
            assert trial % 2, err                # only sparse models can run out of paths
            continue
        assert np.isfinite(h.log_likelihood(labels, out)) or trial % 2


def test_tentative_and_reset(rng):
    h = random_model(rng, 3, 4, 20)
    _, labels = h.sample(20, rng)
    dec = IncrementalDecoder(h, 15)
    assert dec.tentative is None
    for x in labels[:50]:
        dec.push(x)
        tent = dec.tentative
        if dec.committed_frames < dec.n_pushed:
            state, start, n = tent
            assert start == dec.committed_frames and 1 <= n <= dec.n_pushed - start
            assert 0 <= state < 3
    dec.flush()
    assert dec.n_pushed == 0 and dec.committed_frames == 0


def test_unexplainable_stream_raises():
    h = HSMM([1.0, 0.0], [[0.0, 1.0], [1.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]], [[0.5, 0.5]] * 2)
    dec = IncrementalDecoder(h, 100)
    dec.push(0)
    dec.push(1)
    with pytest.raises(DecodingError, match='No gesture phrase sequence'):
        dec.push(0)
    with pytest.raises(ParameterError, match=r'label must be an int in \[0, 2\)'):
        IncrementalDecoder(h, 3).push(5)
    with pytest.raises(ParameterError, match='lag_frames'):
        IncrementalDecoder(h, -1)


@pytest.mark.slow
def test_memory_flat_over_an_hour(rng):
    m, d = 7, 400
    h = random_model(rng, m, 16, d)
    _, labels = h.sample(1200, rng)
    labels = labels[:144000]
    dec = IncrementalDecoder(h, 80)
    for x in labels[:2000]:
        dec.push(x)
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    n_frames = 0
    for x in labels[2000:]:
        for _, _, n in dec.push(x):
            n_frames += n
    now, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(labels) == 144000
    assert peak - base < 10 * 2 ** 20
    assert n_frames >= len(labels) - 2000 - 80 - d


@pytest.mark.parametrize('lag', [5, 40, 10 ** 9])
def test_tentative_path_tiles_the_uncommitted_frames(rng, lag):
    h = random_model(rng, 4, 5, 30)
    _, labels = h.sample(25, rng)
    dec = IncrementalDecoder(h, lag)
    for x in labels[:300]:
        dec.push(x)
        path = dec.tentative_path
        if dec.committed_frames == dec.n_pushed:
            assert path == []
            continue
        assert path[0] == dec.tentative
        assert path[0][1] == dec.committed_frames
        ends = [start + n for _, start, n in path]
        assert [start for _, start, _ in path[1:]] == ends[:-1]        # no gap, no overlap
        assert ends[-1] == dec.n_pushed and all(1 <= n <= h.d_max for _, _, n in path)
        for frame in (0, dec.committed_frames, dec.n_pushed - 7, dec.n_pushed - 1):
            tail = dec.tentative_since(frame)
            # the suffix of the path whose phrases end after `frame`
            assert tail == [p for p in path if p[1] + p[2] > frame]
