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

"""The HSMM's level stream: causal frame levels, E's counting, the two-stream Viterbi."""

import itertools
import math

import numpy as np
import pytest

from gesture_synth.audio.speech_activity import (ENVELOPE_FLOOR, SPEECH_PERCENTILE,
                                                 SPEECH_RANGE_DB)
from gesture_synth.audio.speech_level import (_frame_level, _levels, DB_PER_NEPER,
                                              FrameLevels, frame_levels, HISTOGRAM_STEP_DB,
                                              HISTOGRAM_TOP_DB, log_envelope)
from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.level_stream import count_level_emission, level_edges, LevelStream

RATE = 80.0          # envelope rate [Hz]: 2 samples per 25 ms frame


def direct_levels(env: np.ndarray) -> np.ndarray:
    """Each frame's level by definition: the exact percentile of the prefix, written out."""
    db = 20.0 * np.log10(np.maximum(env, ENVELOPE_FLOOR))
    out = []
    for k in range(len(env) // 2):
        seen = db[:2 * k + 2]
        seen = seen[seen > 20.0 * np.log10(ENVELOPE_FLOOR)]
        if not seen.size:
            out.append(-SPEECH_RANGE_DB)
            continue
        ref = np.percentile(seen, SPEECH_PERCENTILE, method='inverted_cdf')
        frame = db[2 * k:2 * k + 2]
        out.append(np.mean(np.maximum(frame, ref - SPEECH_RANGE_DB) - ref))
    return np.array(out)


def test_frame_levels_match_the_prefix_percentile(rng):
    env = np.exp(rng.normal(-4.0, 1.5, 400))
    env[:30] = 0.0                                       # digital silence first
    got = frame_levels(env, RATE, 200)
    np.testing.assert_allclose(got, direct_levels(env), atol=HISTOGRAM_STEP_DB)
    assert np.all(got[:15] == -SPEECH_RANGE_DB)          # no level before any speech


def test_frame_levels_are_causal_and_chunk_invariant(rng):
    env = np.exp(rng.normal(-4.0, 1.5, 301))
    whole = frame_levels(env, RATE, 152)
    assert len(whole) == 152 and whole[-1] == -SPEECH_RANGE_DB  # beyond the envelope: floor
    meter, parts, i = FrameLevels(RATE), [], 0
    while i < len(env):
        n = int(rng.integers(1, 9))
        parts.append(meter.push(env[i:i + n]))
        i += n
    parts.append(meter.finish())
    np.testing.assert_array_equal(np.concatenate(parts), whole[:151])
    louder_later = env.copy()
    louder_later[200:] *= 100.0
    np.testing.assert_array_equal(frame_levels(louder_later, RATE, 152)[:100], whole[:100])


def test_level_edges_are_quartiles_and_bins_count_edges():
    levels = [np.arange(8.0), np.arange(8.0, 12.0)]
    np.testing.assert_allclose(level_edges(levels, 4), np.quantile(np.arange(12.0),
                                                                   [0.25, 0.5, 0.75]))
    stream = LevelStream(np.array([-20.0, -10.0, -5.0]), np.full((2, 4), 0.25), 1.0)
    np.testing.assert_array_equal(stream.bins([-25, -20, -15, -10, -7, -5, 0]),
                                  [0, 0, 1, 1, 2, 2, 3])
    np.testing.assert_array_equal(stream.labels([0, 1, 2], [-25, -15, 0]), [0, 5, 11])


def test_level_emission_is_counted_like_eq_14():
    grids = [[(0, 0, 3), (1, 3, 2)], [(1, 0, 4)]]
    bins = [np.array([0, 0, 2, 1, 1]), np.array([2, 2, 2, 0])]
    # hand count: class 0 sees bins 0, 0, 2; class 1 sees 1, 1 and 2, 2, 2, 0
    counts = np.array([[2, 0, 1], [1, 2, 3]], dtype=float)
    want = (counts + 1.0) / (counts + 1.0).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(count_level_emission(grids, bins, 2, 3), want)
    np.testing.assert_allclose(count_level_emission(grids, bins, 2, 3, smoothing=0.0),
                               counts / counts.sum(axis=1, keepdims=True))


def brute_force(pi, A, B, E, D, w, labels, levels):
    """Best log score over every segmentation and class sequence (eq. 17, two streams)."""
    T, m, dm = len(labels), len(pi), D.shape[1]
    best = -np.inf
    for cuts in itertools.product([0, 1], repeat=T - 1):
        bounds = [0] + [t + 1 for t, c in enumerate(cuts) if c] + [T]
        durs = np.diff(bounds)
        if durs.max() > dm:
            continue
        for states in itertools.product(range(m), repeat=len(durs)):
            score = np.log(pi[states[0]])
            for k, (j, a, n) in enumerate(zip(states, bounds[:-1], durs)):
                if k:
                    score += np.log(A[states[k - 1], j])
                score += np.log(D[j, n - 1])
                score += w * sum(np.log(B[j, labels[t]]) + np.log(E[j, levels[t]])
                                 for t in range(a, a + n))
            best = max(best, score)
    return best


@pytest.mark.parametrize('trial', range(6))
def test_two_stream_viterbi_equals_brute_force(trial):
    rng = np.random.default_rng(100 + trial)
    m, k, q, dm, T = 2, 3, 2, 3, 6
    pi = rng.dirichlet(np.ones(m))
    A = rng.dirichlet(np.ones(m), m)
    B = rng.dirichlet(np.ones(k), m)
    E = rng.dirichlet(np.ones(q), m)
    D = rng.dirichlet(np.ones(dm), m)
    w = float(rng.uniform(0.3, 1.5))
    labels, bins = rng.integers(0, k, T), rng.integers(0, q, T)
    stream = LevelStream(np.array([0.0]), E, w)
    joint = stream.joint(HSMM(pi, A, B, D))
    segments, score = joint.decode(labels * q + bins)
    assert score == pytest.approx(brute_force(pi, A, B, E, D, w, labels, bins), abs=1e-9)
    assert sum(n for _, _, n in segments) == T


def test_level_stream_round_trips_its_arrays():
    stream = LevelStream(np.array([-9.0, -3.0]), np.array([[0.2, 0.3, 0.5], [0.6, 0.2, 0.2]]),
                         0.4)
    back = LevelStream.from_dict(stream.to_dict())
    np.testing.assert_array_equal(back.edges, stream.edges)
    np.testing.assert_array_equal(back.E, stream.E)
    assert back.emission_weight == 0.4


def searched_reference_db(db_seen: np.ndarray, meter: FrameLevels) -> float:
    """Return the running reference as first written: a search of the cumulative histogram."""
    low = float(np.log(ENVELOPE_FLOOR)) * DB_PER_NEPER
    db_seen = db_seen[db_seen > low]
    if not db_seen.size:
        return float('nan')
    counts = np.zeros(len(meter._counts), dtype=np.int64)
    np.add.at(counts, np.minimum(((db_seen - low) / HISTOGRAM_STEP_DB).astype(int),
                                 len(counts) - 1), 1)
    rank = int(np.ceil(SPEECH_PERCENTILE / 100.0 * len(db_seen)))
    k = int(np.searchsorted(np.cumsum(counts), max(rank, 1)))
    return low + (k + 0.5) * HISTOGRAM_STEP_DB


def test_the_moved_percentile_bin_is_the_searched_one(rng):
    env = np.exp(rng.normal(-4.0, 1.5, 600))
    env[:20] = 0.0                                       # digital silence first
    env[300:400] *= 1e3                                  # the level jumps up, then back
    env[450:] *= 1e-3
    meter, i = FrameLevels(RATE), 0
    db = np.log(np.maximum(env, ENVELOPE_FLOOR)) * DB_PER_NEPER
    while i < len(env):
        n = int(rng.integers(1, 7))
        meter.push(env[i:i + n])
        i += n
        want = searched_reference_db(db[:i], meter)
        got = meter.reference_db()
        assert got == want or (np.isnan(got) and np.isnan(want))


def test_one_frames_joint_label_is_labels_row():
    """The live pairing's scalar joint label is :meth:`LevelStream.labels` of the frame."""
    rng = np.random.default_rng(2)
    stream = LevelStream(np.array([-20.0, -10.0, -10.0, -5.0]), np.full((3, 5), 0.2), 1.0)
    levels = np.concatenate([rng.uniform(-30, 5, 500), [-20.0, -10.0, -5.0, -0.0, 0.0,
                                                        -SPEECH_RANGE_DB, np.nan, np.inf]])
    labels = rng.integers(0, 3, len(levels))
    want = stream.labels(labels, levels)
    got = [stream.joint_label(int(q), float(v)) for q, v in zip(labels, levels)]
    assert got == want.tolist() and all(type(v) is int for v in got)


def levels_one_by_one(env: np.ndarray, rate: float) -> np.ndarray:
    """Each frame's level by np.mean, against the searched reference (an independent form)."""
    per = int(round(rate * 0.025))
    db = np.log(np.maximum(env, ENVELOPE_FLOOR)) * DB_PER_NEPER
    meter, out = FrameLevels(rate), []
    for k in range(0, len(db), per):
        ref = searched_reference_db(db[:k + per], meter)
        frame = db[k:k + per]
        out.append(-SPEECH_RANGE_DB if np.isnan(ref) else
                   float(np.mean(np.maximum(frame, ref - SPEECH_RANGE_DB) - ref)))
    return np.array(out)


@pytest.mark.parametrize('rate', [RATE, 200.0, 40.0])
def test_frame_levels_pushed_in_any_pieces_equal_each_frame_alone(rate):
    """Frames levelled one a push (the live chain) or many together, to the bit as alone."""
    rng = np.random.default_rng(int(rate))
    env = np.abs(rng.standard_normal(4001)) * np.repeat(rng.uniform(0, 0.3, 41), 100)[:4001]
    env[:37] = 0.0                                     # digital silence first: the floor
    env[rng.random(len(env)) < 0.05] = 0.0
    want = levels_one_by_one(env, rate)
    meter, parts = FrameLevels(rate), []
    edges = np.concatenate([[0], np.cumsum(rng.integers(1, 7, 1500))])
    for lo, hi in zip(edges[:-1], edges[1:]):
        parts.append(meter.push(env[lo:hi]))
    parts.append(meter.finish())
    assert np.concatenate(parts).tobytes() == want.tobytes()
    whole = FrameLevels(rate)                          # one push of every frame
    assert np.concatenate([whole.push(env), whole.finish()]).tobytes() == want.tobytes()


class LoopFrameLevels:
    """FrameLevels as it was before its kernel: the per-sample walk in Python (reference)."""

    def __init__(self, rate: float):
        self.per_frame = int(round(float(rate) * 0.025))
        self._low_db = float(np.log(ENVELOPE_FLOOR)) * DB_PER_NEPER
        n_bins = int(np.ceil((HISTOGRAM_TOP_DB - self._low_db) / HISTOGRAM_STEP_DB))
        self._counts = [0] * n_bins
        self._n, self._bin, self._below, self._frame = 0, 0, 0, []

    def push(self, envelope) -> np.ndarray:
        frames, refs = [], []
        top = len(self._counts) - 1
        for v in (log_envelope(envelope) * DB_PER_NEPER).tolist():
            self._frame.append(v)
            if v > self._low_db:
                k = min(int((v - self._low_db) / HISTOGRAM_STEP_DB), top)
                self._counts[k] += 1
                self._n += 1
                self._below += k < self._bin
            if len(self._frame) == self.per_frame:
                frames.append(self._frame)
                refs.append(self.reference_db())
                self._frame = []
        if len(frames) == 1:
            return np.array([_frame_level(frames[0], refs[0])])
        return _levels(np.asarray(frames, dtype=float).reshape(len(frames), self.per_frame),
                       np.asarray(refs, dtype=float))

    def finish(self) -> np.ndarray:
        if not self._frame:
            return np.zeros(0)
        ref, frame, self._frame = self.reference_db(), self._frame, []
        return np.array([_frame_level(frame, ref)])

    def reference_db(self) -> float:
        if self._n == 0:
            return float('nan')
        rank = max(math.ceil(SPEECH_PERCENTILE / 100.0 * self._n), 1)
        counts = self._counts
        while self._below + counts[self._bin] < rank:
            self._below += counts[self._bin]
            self._bin += 1
        while self._bin > 0 and self._below >= rank:
            self._bin -= 1
            self._below -= counts[self._bin]
        return self._low_db + (self._bin + 0.5) * HISTOGRAM_STEP_DB


def test_state(meter) -> tuple:
    """Return what a meter carries: histogram, count, bin, count under it, frame so far."""
    return (list(np.asarray(meter._counts).tolist()), meter._n, meter._bin, meter._below,
            [float(v) for v in meter._frame])


test_state.__test__ = False                  # a helper, not a test


def level_envelope(rng, n: int) -> np.ndarray:
    """Return an envelope with digital silence, jumps, quiet and over-range (> top bin) parts."""
    env = np.exp(rng.normal(-4.0, 3.0, n)) * np.repeat(rng.uniform(0, 2, n // 50 + 1), 50)[:n]
    env[:int(rng.integers(0, 60))] = 0.0
    env[rng.random(n) < 0.1] = 0.0
    env[rng.random(n) < 0.01] = 1e9                   # louder than the histogram's top
    return env


@pytest.mark.parametrize('rate', [RATE, 200.0, 40.0])
def test_the_kernel_walk_is_the_python_loop_to_the_bit(rate):
    """Pushes of any size (none, one sample, frames): levels, references and state as before."""
    rng = np.random.default_rng(int(rate) + 7)
    for trial in range(12):
        env = level_envelope(rng, int(rng.integers(0, 900)))
        meter, loop, got, want, i = FrameLevels(rate), LoopFrameLevels(rate), [], [], 0
        while i < len(env):
            n = int(rng.integers(0, 13))
            got.append(meter.push(env[i:i + n]))
            want.append(loop.push(env[i:i + n]))
            i += n
            assert test_state(meter) == test_state(loop)
            a, b = meter.reference_db(), loop.reference_db()
            assert a == b or (np.isnan(a) and np.isnan(b))
        got.append(meter.finish())
        want.append(loop.finish())
        assert np.concatenate(got).tobytes() == np.concatenate(want).tobytes()
        whole, big = LoopFrameLevels(rate), FrameLevels(rate)    # one big push, as offline
        one = np.concatenate([big.push(env), big.finish()])
        assert one.tobytes() == np.concatenate([whole.push(env), whole.finish()]).tobytes()
        assert one.tobytes() == np.concatenate(got).tobytes()   # chunks: the one push


def test_a_long_envelope_in_one_push_is_the_loops(rng):
    """The offline form: a minute's envelope (4800 frames) at once, and its last state."""
    env = level_envelope(rng, 9601)
    meter, loop = FrameLevels(RATE), LoopFrameLevels(RATE)
    assert meter.push(env).tobytes() == loop.push(env).tobytes()
    assert test_state(meter) == test_state(loop)
    assert meter.finish().tobytes() == loop.finish().tobytes()
    loop = LoopFrameLevels(RATE)                       # 4800 frames and a last sample
    assert frame_levels(env, RATE, 4810).tobytes() == np.concatenate(
        [loop.push(env), loop.finish(), np.full(9, -SPEECH_RANGE_DB)]).tobytes()
