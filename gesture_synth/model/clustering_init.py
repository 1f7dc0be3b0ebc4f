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

"""Initial parameters of the parallel-branch HMM: segments -> k-means -> state statistics.

Every branch starts from k-means over fixed-length segment descriptors, each segment's
frames split equally over the branch's N states; the seed spans of the semi-supervised mode
(§2.2.1) are checked and turned into per-frame owners here as well.
"""

import numpy as np

from gesture_synth.model.branch_hmm import join_transmat


# ---------------------------------------------------------------------------------------------
# Initialisation: segments -> k-means -> equal splits -> state statistics
# ---------------------------------------------------------------------------------------------

def _segments(mask: np.ndarray, lengths: np.ndarray, seg_len: int, n_states: int) -> list:
    """Cut the runs of ``mask`` inside each sequence into segments of seg_len frames.

    A run shorter than seg_len but of at least n_states frames is one segment; a tail that is
    too short joins the previous segment. Returns (start, end) pairs into X.
    """
    bounds, offset = [], 0
    for n in lengths:
        m = np.concatenate([[False], mask[offset:offset + n], [False]])
        edges = np.flatnonzero(np.diff(m.astype(np.int8)))
        for a, b in zip(edges[::2], edges[1::2]):
            run = b - a
            if run < n_states:
                continue
            k = max(run // seg_len, 1)
            cuts = [a + i * seg_len for i in range(k)] + [b]
            bounds += [(offset + s, offset + e) for s, e in zip(cuts[:-1], cuts[1:])]
        offset += n
    return bounds


def _descriptors(X: np.ndarray, bounds: list, n_parts: int) -> np.ndarray:
    """Concatenated means of n_parts equal splits of each segment [shape=(n_seg, parts·D)]."""
    out = np.empty((len(bounds), n_parts * X.shape[1]))
    for i, (a, b) in enumerate(bounds):
        parts = np.array_split(np.arange(a, b), n_parts)
        out[i] = np.concatenate([X[p].mean(axis=0) for p in parts])
    return out


def _cluster(desc: np.ndarray, n_clusters: int, seed) -> np.ndarray:
    """k-means labels of the descriptors (standardised per column).

    (sklearn.cluster is imported here: only training clusters, and importing it took 0.4 s
    of CPU from every node's start.)
    """
    from sklearn.cluster import KMeans
    if n_clusters == 1:
        return np.zeros(len(desc), dtype=int)
    z = (desc - desc.mean(axis=0)) / (desc.std(axis=0) + 1e-12)
    km = KMeans(n_clusters=n_clusters, n_init=4, random_state=seed)
    return km.fit_predict(z)


def _assign(bounds: list, branch: np.ndarray, n_states: int, n_frames: int) -> np.ndarray:
    """Give frame t the state of its equal split of its segment; -1 outside every segment."""
    state = np.full(n_frames, -1)
    for (a, b), m in zip(bounds, branch):
        for n, part in enumerate(np.array_split(np.arange(a, b), n_states)):
            state[part] = m * n_states + n
    return state


def _state_params(X: np.ndarray, state: np.ndarray, n_total: int, covariance_type: str,
                  min_covar: float, fallback=None) -> tuple:
    """Means and covariances (hmmlearn's raw form) of the frames assigned to each state.

    A state with fewer than 2 frames takes ``fallback`` (means, full covars) if given, else
    the global mean and covariance.
    """
    d = X.shape[1]
    g_mean, g_cov = X.mean(axis=0), np.atleast_2d(np.cov(X.T)) + min_covar * np.eye(d)
    means = np.tile(g_mean, (n_total, 1))
    covs = np.tile(g_cov, (n_total, 1, 1))
    if fallback is not None:
        means[:], covs[:] = fallback
    for s in range(n_total):
        x = X[state == s]
        if len(x) >= 2:
            means[s] = x.mean(axis=0)
            covs[s] = np.atleast_2d(np.cov(x.T, bias=True)) + min_covar * np.eye(d)
    diag = np.diagonal(covs, axis1=1, axis2=2)
    raw = {'full': covs, 'diag': diag.copy(), 'spherical': diag.mean(axis=1),
           'tied': covs.mean(axis=0)}[covariance_type]
    return means, raw


def _branch_transmat(p_state: np.ndarray, n_states: int) -> np.ndarray:
    """Transmat from per-branch self-loop probabilities, exits uniform over branches."""
    n_br = len(p_state)
    p_self = np.repeat(p_state, n_states)
    p_adv = 1.0 - p_self
    p_exit = np.repeat((1.0 - p_state)[:, None] / n_br, n_br, axis=1)
    if n_states == 1:
        p_self[:] = 0.0
        p_exit = np.full((n_br, n_br), 1.0 / n_br)
    return join_transmat(p_self, p_adv, p_exit, n_states)


def _p_from_duration(frames_per_state) -> np.ndarray:
    """Self-loop probability for a mean state duration [frames], kept off 0 and 1."""
    return np.clip(1.0 - 1.0 / np.maximum(frames_per_state, 1.0), 0.1, 0.9)
