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

"""Energy sub-classes split each class at its phrases' median energy (issue 20)."""

import numpy as np

from gesture_synth.model.energy_classes import split_by_energy
from gesture_synth.model.training import find_recordings, train, TrainingSettings


def _take(rng, speeds, labels, n=20):
    """Return a take of phrases of n frames, each a random walk of the given step size."""
    steps = np.concatenate([s * rng.standard_normal((n, 12)) for s in speeds])
    segs = [(lab, k * n, n) for k, lab in enumerate(labels)]
    return np.cumsum(steps, axis=0).reshape(-1, 4, 3), segs


def test_each_class_splits_at_its_own_median_energy(rng):
    speeds = [[0.1, 1.0, 0.2, 2.0, 0.5], [3.0, 0.05, 0.7, 1.5]]
    labels = [[0, 0, 1, 1, 0], [0, 1, 1, 1]]
    takes = [_take(rng, s, lab) for s, lab in zip(speeds, labels)]
    segs, names, parent = split_by_energy([t[1] for t in takes], [t[0] for t in takes],
                                          ['a', 'b'])
    assert names == ['a·calm', 'a·vivid', 'b·calm', 'b·vivid']
    assert parent.tolist() == [0, 0, 1, 1]
    # Brute force: within each class, the phrases ranked by step size (the walks' energy
    # follows it); the upper half (ties impossible here) is vivid.
    flat = [(lab, s) for sp, labs in zip(speeds, labels) for s, lab in zip(sp, labs)]
    got = [lab for take in segs for lab, _, _ in take]
    for c in (0, 1):
        mine = sorted(s for lab, s in flat if lab == c)
        cut = np.median(mine)
        for (lab, s), new in zip(flat, got):
            if lab == c:
                assert new == 2 * c + int(s > cut)
    assert [(a, n) for take in segs for _, a, n in take] == \
        [(a, n) for _, take in takes for _, a, n in take]


def test_a_class_too_small_to_halve_stays_whole(rng):
    angles, segs = _take(rng, [0.1, 1.0, 0.3, 0.2, 0.9, 0.4, 0.6], [0, 0, 0, 1, 1, 1, 1])
    out, names, parent = split_by_energy([segs], [angles], ['a', 'b'], min_phrases=2)
    assert names == ['a', 'b·calm', 'b·vivid'] and parent.tolist() == [0, 1, 1]
    labels = [lab for lab, _, _ in out[0]]
    assert labels[:3] == [0, 0, 0]
    assert sorted(labels[3:]) == [1, 1, 2, 2]


def test_a_trained_model_decodes_halves_whose_pools_differ_in_energy(synthetic_corpus):
    recordings = find_recordings(synthetic_corpus)[:4]
    model, report = train(recordings, TrainingSettings(seed=0, energy_classes=True),
                          progress=False)
    parent = model.settings['class_parent']
    assert len(parent) == model.hsmm.n_states == len(model.class_names)
    assert sorted(set(parent)) == list(range(model.gesture_hmm.n_branches_))
    pool = model.pool
    for c in set(parent):
        halves = [k for k, p in enumerate(parent) if p == c]
        if len(halves) == 2:
            energy = [np.mean([np.mean(np.diff(pool.phrase(u), axis=0) ** 2)
                               for u in np.flatnonzero(pool.labels == k)]) for k in halves]
            assert energy[0] < energy[1], (model.class_names, energy)
    segs = [(1, 0, 5), (0, 5, 3)]
    assert model.clusterer_classes(segs) == [(parent[1], 0, 5), (parent[0], 5, 3)]
    assert 'phrases' in report.summary()
