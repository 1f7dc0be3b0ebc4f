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

"""The synthetic speaker's gesture process: its classes, their style and the true chain.

Gesture classes like Table 1 (rest, symmetric, left, right, asymmetric) follow a
semi-Markov chain with a known transition matrix (zero diagonal), initial distribution and
per-class duration pmfs on the 25 ms grid (discretised gamma, truncated to [min, D_max]):
the HSMM's Λ = A, D, Π that ``truth.json`` records (:mod:`gesture_synth.corpus.truth`).
The chain is sampled first and the speech and motion are made to fit it
(:mod:`gesture_synth.corpus.synthetic_speech`, :mod:`gesture_synth.corpus.synthetic_motion`),
so its statistics are the truth exactly.
"""

import numpy as np
from scipy import stats

from gesture_synth.timing import D_MAX_FRAMES, HOP_S

CLASS_NAMES = ('rest', 'symmetric', 'left', 'right', 'asymmetric')
#: True gesture transition matrix A (row = from, column = to; zero diagonal, eq. 13). With
#: DURATION_MEAN_S it gives the gesturing time two arms / left / right ≈ 0.66 / 0.11 / 0.23,
#: the shares of the real speaker's strokes (speaker_stats 'strokes: hands').
TRANSMAT = np.array([[0.00, 0.40, 0.12, 0.20, 0.28],
                     [0.40, 0.00, 0.12, 0.23, 0.25],
                     [0.40, 0.25, 0.00, 0.15, 0.20],
                     [0.40, 0.25, 0.10, 0.00, 0.25],
                     [0.40, 0.25, 0.12, 0.23, 0.00]])
#: True initial class distribution Π.
STARTPROB = np.array([0.6, 0.1, 0.1, 0.1, 0.1])
#: Gamma duration laws per class: mean [s], shape, shortest phrase [s].
DURATION_MEAN_S = (1.2, 2.0, 1.4, 1.8, 2.0)
DURATION_SHAPE = (4.0, 5.0, 5.0, 5.0, 5.0)
DURATION_MIN_S = (0.5, 0.75, 0.75, 0.75, 0.75)


#: Per class: stroke amplitude of the left and right arm (relative, before calibration),
#: the right arm's lag [s], and the espeak-ng amplitude, pitch offset and rate factor.
CLASS_STYLE = {
    'rest': dict(beat=(0.0, 0.0), lag=0.0, amplitude=0, pitch=0, rate=1.0),
    'symmetric': dict(beat=(1.0, 1.0), lag=0.0, amplitude=90, pitch=12, rate=0.95),
    'left': dict(beat=(1.0, 0.0), lag=0.0, amplitude=60, pitch=0, rate=1.0),
    'right': dict(beat=(0.0, 1.0), lag=0.0, amplitude=60, pitch=-4, rate=1.05),
    'asymmetric': dict(beat=(1.0, 0.5), lag=0.12, amplitude=75, pitch=6, rate=1.1),
}


def duration_pmfs(*, hop_s: float = HOP_S, d_max: int = D_MAX_FRAMES) -> np.ndarray:
    """Return the true duration pmfs [shape=(n_classes, d_max)]; ``[i, d-1] = P(d frames)``.

    Each is a gamma law (DURATION_MEAN_S, DURATION_SHAPE) integrated over the frame bins
    ``[(d-½)δ, (d+½)δ)``, zero below DURATION_MIN_S, renormalised on [min, d_max].
    """
    d = np.arange(1, d_max + 1)
    out = np.zeros((len(CLASS_NAMES), d_max))
    for i, (mean, shape, dmin) in enumerate(zip(DURATION_MEAN_S, DURATION_SHAPE,
                                                DURATION_MIN_S)):
        law = stats.gamma(shape, scale=mean / shape)
        p = law.cdf((d + 0.5) * hop_s) - law.cdf((d - 0.5) * hop_s)
        p[d < int(round(dmin / hop_s))] = 0.0
        out[i] = p / p.sum()
    return out


def sample_phrases(rng: np.random.Generator, total_s: float) -> list:
    """Sample gesture phrases from the true semi-Markov chain until total_s is reached.

    Returns
    -------
    list of (class index, duration [frames of HOP_S])
        Whole phrases; their total is the first sum >= total_s (at most one phrase longer).
    """
    cdf_d = np.cumsum(duration_pmfs(), axis=1)
    cdf_a = np.cumsum(TRANSMAT, axis=1)
    state = int(np.searchsorted(np.cumsum(STARTPROB), rng.random(), side='right'))
    out, t = [], 0
    target = int(np.ceil(total_s / HOP_S))
    while t < target:
        d = int(np.searchsorted(cdf_d[state], rng.random() * cdf_d[state, -1],
                                side='right')) + 1
        out.append((state, d))
        t += d
        state = int(np.searchsorted(cdf_a[state], rng.random() * cdf_a[state, -1],
                                    side='right'))
    return out
