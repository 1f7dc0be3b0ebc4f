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

"""The parameters a fitted parallel-branch HMM decodes with, without hmmlearn.

A model read from a file only decodes (Viterbi over the block kernels, eq. 5) and scores:
it needs the start and transition probabilities and diagonal Gaussian emissions, not
Baum-Welch. :class:`BranchGaussians` holds those under the names of hmmlearn's
``GaussianHMM`` (``startprob_``, ``transmat_``, ``means_``, ``_covars_`` in its raw per-type
form, ``covars_`` as full matrices), so that
:class:`~gesture_synth.model.clustering.ParallelBranchHMM` reads either; hmmlearn and
scikit-learn (0.5-0.8 s to import on a 2-core machine, issue 22) are then imported only by
training (:mod:`gesture_synth.model.branch_em`).
"""

import numpy as np

#: The covariance types held here; 'full' and 'tied' models keep hmmlearn's densities.
DIAGONAL_TYPES = frozenset({'diag', 'spherical'})


def diagonal_loglik(means: np.ndarray, covars: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Return Gaussian log-densities of every frame under every state [shape=(T, S)].

    ``means`` [shape=(S, D)], ``covars`` the variances, (S, D) ('diag') or (S,)
    ('spherical'), ``x`` [shape=(T, D)]. Two matrix products about the states' centre;
    hmmlearn's own builds a (T, S, D) temporary instead, gigabytes at S = 400. The
    (T, S) sums are taken in place in the first product, the same operations in the same
    order as ``-0.5 * ((xc ** 2) @ prec.T - 2.0 * xc @ (mc * prec).T + const)``, to the bit,
    without its three (T, S) temporaries (the offline hour labels 144,000 frames).
    """
    var = np.maximum(np.broadcast_to(np.asarray(covars).reshape(len(means), -1),
                                     means.shape), np.finfo(float).tiny)
    centre = means.mean(axis=0)
    xc, mc = x - centre, means - centre
    prec = 1.0 / var
    const = np.log(2 * np.pi) * x.shape[1] + np.log(var).sum(axis=1) \
        + (mc ** 2 * prec).sum(axis=1)
    out = (xc ** 2) @ prec.T
    out -= (2.0 * xc) @ (mc * prec).T
    out += const
    out *= -0.5
    return np.ascontiguousarray(out)


class BranchGaussians:
    """Start, transition and diagonal-Gaussian emission parameters of an expanded model.

    Parameters
    ----------
    covariance_type : {'diag', 'spherical'}
    startprob : np.ndarray [shape=(S,)]
    transmat : np.ndarray [shape=(S, S)]
    means : np.ndarray [shape=(S, D)]
    covars : np.ndarray [shape=(S, D) or (S,)]
        Variances, in hmmlearn's raw form of the covariance type.

    Raises
    ------
    ValueError
        The arrays do not fit together or are not distributions and variances (the checks
        of hmmlearn's ``_check``, so that a bad file is refused as before).
    """

    def __init__(self, covariance_type: str, startprob, transmat, means, covars):
        if covariance_type not in DIAGONAL_TYPES:
            raise ValueError(f'covariance_type={covariance_type!r}: BranchGaussians holds '
                             f'{sorted(DIAGONAL_TYPES)}; use hmmlearn for the others')
        self.covariance_type = covariance_type
        self.startprob_ = np.asarray(startprob, dtype=float)
        self.transmat_ = np.asarray(transmat, dtype=float)
        self.means_ = np.asarray(means, dtype=float)
        self._covars_ = np.array(covars, dtype=float, copy=True)
        self.n_components = len(self.means_)
        self.n_features = self.means_.shape[1] if self.means_.ndim == 2 else 0
        self._check()

    def _check(self) -> None:
        """Raise ValueError unless the parameters describe one valid model."""
        s = self.n_components
        if self.means_.ndim != 2:
            raise ValueError(f'means_ must have shape (n_components, n_features), got '
                             f'{self.means_.shape}')
        if self.startprob_.shape != (s,) or not np.allclose(self.startprob_.sum(), 1):
            raise ValueError(f'startprob_ must be {s} probabilities that sum to 1')
        if self.transmat_.shape != (s, s) or not np.allclose(self.transmat_.sum(axis=1), 1):
            raise ValueError(f'transmat_ must be ({s}, {s}) with rows that sum to 1')
        want = (s,) if self.covariance_type == 'spherical' else self.means_.shape
        if self._covars_.shape != want or not np.all(self._covars_ > 0):
            raise ValueError(f"'{self.covariance_type}' covars must be positive, of shape "
                             f'{want}; got {self._covars_.shape}')

    @property
    def covars_(self) -> np.ndarray:
        """Covariance matrices [shape=(S, D, D)], as hmmlearn's ``covars_`` gives them."""
        var = np.broadcast_to(self._covars_.reshape(self.n_components, -1), self.means_.shape)
        return var[:, :, None] * np.eye(self.n_features)[None]

    def loglik(self, x: np.ndarray) -> np.ndarray:
        """Return emission log-likelihoods [shape=(n_frames, S)] (:func:`diagonal_loglik`)."""
        return diagonal_loglik(self.means_, self._covars_, x)
