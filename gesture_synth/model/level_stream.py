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

"""The speech level as a second emission stream of the HSMM (not in the paper).

The paper's HSMM observes one stream, the frame-level prosody labels ξ (eq. 5), through
B[j, ξ] (eq. 14). This stream adds a second observation per 25 ms frame, the bin q of the
frame's speech level (:class:`~gesture_synth.audio.speech_level.FrameLevels`: dB against
the causal running level of the speech, so training and both timings compute it alike),
with its own matrix E[j, q] counted like eq. 14, frame by frame, over the same training
phrases. (B is counted phrase by phrase by default, :func:`~gesture_synth.model.hsmm.
phrase_emission_counts`; E is not: its few bins are quantiles of the training frames, each
met in most phrases, so no bin is rare enough for one long phrase to decide its column.
Counted phrase by phrase too, E cost the pauses their rest, 0.46× the speaker's KE ratio
against 0.69×, and the live chain its first fold's margin over the ablations, +0.020
against +0.049: ZEGGS 3-fold CV, training seeds 0–4.)
The streams are taken as independent given the class, so eq. 17's emission term becomes

    b_j(ξ_t, q_t)^w = (B[j, ξ_t] · E[j, q_t])^w,

which is an HSMM over the joint label ξ·Q + q with B ⊗ E as its emission matrix: both
decoders (offline and incremental) run unchanged on joint labels (:meth:`LevelStream.joint`).
The emission weight w is refitted on the joint stream as training fits it for B
(:func:`~gesture_synth.model.model_selection.choose_emission_weight`).

Why a departure: eq. 17 lets the prosody labels choose the class, and the labels are
normalised per utterance, so how loud the speech is never reached the class; within speech
the learned mapping barely beat ablations that keep every post-decoding stage (issue 20).
With this stream, on the ZEGGS take (``benchmarks/bench_within_speech.py --level-emission``,
3-fold CV, 5 training seeds), the utterance timing beats every such ablation in every fold
(interior-speech r pooled 0.35 against the best ablation's 0.20), but live at lag 1 s it
falls to 0.23 (0.28 without it), so training leaves it off by default (the README's
decision entry has the tables).

The Q bins are the quantiles of the training frames' levels (quartiles, Q = LEVEL_BINS):
equally populated bins are the principle (each bin's row of E is counted from a quarter of
the frames, whatever the speaker's level distribution), not a tuned threshold.
"""

import bisect
from dataclasses import dataclass
import math
import warnings

import numpy as np

from gesture_synth.model.hsmm import HSMM
from gesture_synth.errors import ParameterError

#: Level bins Q: quartiles of the training frames' levels.
LEVEL_BINS = 4


@dataclass
class LevelStream:
    """E, the level bins' edges and the emission weight w of the joint stream.

    Attributes
    ----------
    edges : np.ndarray [shape=(Q - 1,), dB]
        Increasing inner bin edges; a level's bin is the count of edges strictly below it,
        so a level on an edge falls in the lower bin. Quartiles tie where many frames share
        a level (ZEGGS: 64 % of the frames lie at the −SPEECH_RANGE_DB floor, quiet speech
        and pauses): the floor then stays the lowest bin of its own, and the bins between
        tied edges stay empty (E keeps only the pseudo-count there).
    E : np.ndarray [shape=(M, Q)]
        E[j, q] = P(level bin q | gesture class j), counted like eq. 14.
    emission_weight : float
        w of eq. 17 for the joint stream.
    """

    edges: np.ndarray
    E: np.ndarray
    emission_weight: float

    def __post_init__(self):
        self.edges = np.asarray(self.edges, dtype=float).reshape(-1)
        self.E = np.asarray(self.E, dtype=float)
        if self.E.ndim != 2 or self.E.shape[1] != len(self.edges) + 1:
            raise ParameterError(f'level stream: E of shape {self.E.shape} does not fit '
                                 f'{len(self.edges)} bin edges.')
        if np.any(np.diff(self.edges) < 0):
            raise ParameterError('level stream: the bin edges must be increasing.')

    @property
    def n_bins(self) -> int:
        """Q, the number of level bins."""
        return self.E.shape[1]

    def bins(self, levels: np.ndarray) -> np.ndarray:
        """Return each frame's level bin q [shape=(n,), int]."""
        return np.searchsorted(self.edges, np.asarray(levels, dtype=float),
                               side='left').astype(np.int64)

    def joint_label(self, prosody_label: int, level_db: float) -> int:
        """Return :meth:`labels` of one frame as an int: ξ·Q + its level's bin.

        ``bisect_left`` on the edges is ``searchsorted(side='left')`` for a finite level;
        the live chain pairs one frame at a time, where the arrays cost more than the
        search (bench_streaming, issue 22).
        """
        if not math.isfinite(level_db):
            return int(self.labels(np.array([prosody_label]), np.array([level_db]))[0])
        return int(prosody_label) * self.n_bins + bisect.bisect_left(self.edges.tolist(),
                                                                     level_db)

    def labels(self, prosody_labels: np.ndarray, levels: np.ndarray) -> np.ndarray:
        """Return the joint labels ξ·Q + q of frames (prosody labels and levels [dB])."""
        lab = np.asarray(prosody_labels, dtype=np.int64)
        return lab * self.n_bins + self.bins(np.asarray(levels)[:len(lab)])

    def joint(self, hsmm: HSMM) -> HSMM:
        """Return the HSMM over joint labels: B ⊗ E (independent streams), weight w."""
        if hsmm.n_states != self.E.shape[0]:
            raise ParameterError(f'level stream: E has {self.E.shape[0]} classes, the HSMM '
                                 f'{hsmm.n_states}.')
        b = (hsmm.B[:, :, None] * self.E[:, None, :]).reshape(hsmm.n_states, -1)
        return HSMM(hsmm.pi, hsmm.A, b, hsmm.D, emission_weight=self.emission_weight)

    def to_dict(self) -> dict:
        """Return the plain arrays of the model file's ``level`` component."""
        return {'edges': self.edges.copy(), 'E': self.E.copy(),
                'emission_weight': np.array(self.emission_weight)}

    @classmethod
    def from_dict(cls, d: dict) -> 'LevelStream':
        """Rebuild the stream from :meth:`to_dict`'s arrays."""
        return cls(d['edges'], d['E'], float(d['emission_weight']))


def level_edges(levels: list, n_bins: int = LEVEL_BINS) -> np.ndarray:
    """Return the inner edges of ``n_bins`` equally populated bins of the frames' levels."""
    return np.quantile(np.concatenate(levels), np.arange(1, n_bins) / n_bins)


def count_level_emission(grids: list, bins: list, n_states: int, n_bins: int, *,
                         smoothing: float = 1.0) -> np.ndarray:
    """Return E[j, q] counted over the training phrases like eq. 14 (same pseudo-count).

    ``grids`` are the training takes' gesture phrases on the 25 ms grid, ``bins`` their
    frames' level bins; the counting is :meth:`HSMM.estimate`'s, with the bins as labels.
    """
    with warnings.catch_warnings():      # its duration warnings were given for B already
        warnings.simplefilter('ignore')
        return HSMM.estimate(list(zip(grids, bins)), n_states=n_states, n_labels=n_bins,
                             smoothing=smoothing).B
