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

"""The parallel-branch topology: dense expanded matrices <-> (self, advance, exit) blocks.

The hmmlearn model that trains it is :mod:`gesture_synth.model.branch_em`, the parameters a
fitted model decodes with are :mod:`gesture_synth.model.branch_gaussians`; this module
imports neither hmmlearn nor scikit-learn (0.5-0.8 s to import, issue 22).
"""

import numpy as np


def topology_mask(n_branches: int, n_states: int) -> np.ndarray:
    """Return the allowed transitions of the expanded model [shape=(S, S), bool], S = M·N."""
    s = n_branches * n_states
    mask = np.eye(s, dtype=bool)
    idx = np.arange(s)
    inner = idx[(idx % n_states) < n_states - 1]
    mask[inner, inner + 1] = True
    last = idx[idx % n_states == n_states - 1]
    mask[np.ix_(last, idx[::n_states])] = True
    return mask


def split_transmat(transmat: np.ndarray, n_branches: int, n_states: int) -> tuple:
    """Split a dense transmat into (p_self (S,), p_adv (S,), p_exit (M, M)).

    With N = 1 the self-loop of a branch is one of its exits, so p_self is 0 there.
    """
    s = n_branches * n_states
    idx = np.arange(s)
    p_exit = transmat[np.ix_(idx[n_states - 1::n_states], idx[::n_states])].copy()
    p_self = np.diag(transmat).copy()
    if n_states == 1:
        p_self[:] = 0.0
    p_adv = np.zeros(s)
    inner = idx[(idx % n_states) < n_states - 1]
    p_adv[inner] = transmat[inner, inner + 1]
    return p_self, p_adv, p_exit


def join_transmat(p_self, p_adv, p_exit, n_states: int) -> np.ndarray:
    """Inverse of :func:`split_transmat`: the dense expanded matrix [shape=(S, S)]."""
    n_branches = p_exit.shape[0]
    s = n_branches * n_states
    idx = np.arange(s)
    out = np.diag(np.asarray(p_self, dtype=float))
    inner = idx[(idx % n_states) < n_states - 1]
    out[inner, inner + 1] = p_adv[inner]
    out[np.ix_(idx[n_states - 1::n_states], idx[::n_states])] += p_exit
    return out


def _safe_log(a: np.ndarray) -> np.ndarray:
    with np.errstate(divide='ignore'):
        return np.log(a)


def initial_transmat(n_branches: int, n_states: int, mean_state_frames: float) -> np.ndarray:
    """Left-to-right transmat with geometric state durations of the given mean [frames].

    Exits are spread uniformly over all branches. No allowed entry is 0 (Baum–Welch could
    never revive it), so the self-loop probability is kept within [0.1, 0.9].
    """
    p = float(np.clip(1.0 - 1.0 / max(mean_state_frames, 1.0), 0.1, 0.9))
    s = n_branches * n_states
    p_self = np.full(s, p)
    p_adv = np.full(s, 1.0 - p)
    p_exit = np.full((n_branches, n_branches), (1.0 - p) / n_branches)
    if n_states == 1:
        p_self[:] = 0.0
        p_exit = np.full((n_branches, n_branches), 1.0 / n_branches)
    return join_transmat(p_self, p_adv, p_exit, n_states)
