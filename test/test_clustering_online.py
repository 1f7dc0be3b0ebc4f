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

"""Tests of the fixed-lag online labeller against the offline Viterbi of the same model."""

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.model.clustering_online import OnlineLabeller
from gesture_synth.errors import ParameterError


def noisy_stream(rng, n_classes=4, n_features=3, n_segments=80, noise=1.0):
    """Return noisy piecewise-constant segments (noisy enough that a short lag errs)."""
    poses = rng.normal(scale=2.0, size=(n_classes, n_features))
    x = [poses[k] + rng.normal(scale=noise, size=(int(rng.integers(6, 20)), n_features))
         for k in rng.integers(n_classes, size=n_segments)]
    return np.concatenate(x)


def run(labeller, x):
    """Push every frame, then flush; return labels and the worst commit delay [frames]."""
    got, delay = {}, 0
    for t, row in enumerate(x):
        for frame, label in labeller.push(row):
            assert frame not in got, 'a frame was committed twice'
            assert frame <= t
            got[frame] = label
            delay = max(delay, t - frame)
    tail = labeller.flush()
    for frame, label in tail:
        assert frame not in got
        got[frame] = label
    assert sorted(got) == list(range(len(x)))
    return np.array([got[t] for t in range(len(x))]), delay


@pytest.fixture(scope='module')
def fitted():
    rng = np.random.default_rng(20161011)
    x = noisy_stream(rng)
    return x, ParallelBranchHMM(4, 3, random_state=0).fit(x)


@pytest.mark.parametrize('covariance_type', ['diag', 'full', 'tied', 'spherical'])
def test_long_lag_equals_offline_viterbi(rng, covariance_type):
    x = noisy_stream(rng, n_segments=40)
    model = ParallelBranchHMM(4, 3, covariance_type=covariance_type, random_state=0).fit(x)
    labels, _ = run(OnlineLabeller(model, len(x)), x)
    assert_array_equal(labels, model.predict(x))


def test_agreement_rises_with_the_lag_and_commits_keep_the_bound(fitted):
    x, model = fitted
    offline = model.predict(x)
    agreement = []
    for lag in (2, 5, 20):
        labels, delay = run(OnlineLabeller(model, lag), x)
        assert delay <= lag
        agreement.append(np.mean(labels == offline))
    assert agreement[0] < 1.0  # the test data is hard enough for a short lag to err
    assert agreement[0] <= agreement[1] <= agreement[2]
    assert agreement[2] >= 0.99


def test_lag_zero_commits_every_frame_at_once(fitted):
    x, model = fitted
    labeller = OnlineLabeller(model, 0)
    for t, row in enumerate(x[:50]):
        assert [f for f, _ in labeller.push(row)] == [t]
    assert labeller.flush() == []


def test_flush_resets_for_a_new_sequence(fitted):
    x, model = fitted
    labeller = OnlineLabeller(model, 10)
    first, _ = run(labeller, x[:100])
    second, _ = run(labeller, x[100:])
    offline = model.predict(x, lengths=[100, len(x) - 100])
    assert_array_equal(np.concatenate([first, second]), offline)


def test_semi_supervised_model_streams_too(rng):
    x = noisy_stream(rng, n_segments=40, noise=0.3)
    model = ParallelBranchHMM(2, 3, random_state=0, n_iter=5)
    model.fit_semi_supervised(x, [('rest', 0, 12)])
    labels, _ = run(OnlineLabeller(model, len(x)), x)
    assert_array_equal(labels, model.predict(x))


def test_bad_arguments_are_refused(fitted):
    x, model = fitted
    with pytest.raises(ParameterError, match='fitted ParallelBranchHMM'):
        OnlineLabeller(ParallelBranchHMM(2, 3), 5)
    with pytest.raises(ParameterError, match='lag_frames'):
        OnlineLabeller(model, -1)
    labeller = OnlineLabeller(model, 5)
    with pytest.raises(ParameterError, match='3 finite features'):
        labeller.push(x[0, :2])
    with pytest.raises(ParameterError, match='non-finite'):
        labeller.push(np.array([0.0, np.nan, 1.0]))
