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

"""Digital Butterworth filters as second-order sections, and the filter that runs them.

The rhythm envelope (§2.3) needs two 4th-order Butterworth filters and a stateful cascade
of biquads; these are the textbook designs (analog prototype poles on the unit circle, the
low-pass or band-pass transform at pre-warped edges, the bilinear transform), written here
so that a fresh process need not import ``scipy.signal`` (0.8 s on a 2-core machine, more
than the whole synthesis of a short utterance: issue 22). The sections use scipy's layout,
``[b0, b1, b2, 1, a1, a2]`` per row, and :func:`sosfilt` its state layout (direct form II
transposed, ``zi`` of shape (n_sections, 2)), so ``scipy.signal.sosfilt`` runs them too;
test_rhythm checks both against scipy.
"""

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.kernels import kernel

_BTYPES = frozenset({'lowpass', 'bandpass'})


def butter_sos(order: int, cutoff_hz, *, fs: float, btype: str = 'lowpass') -> np.ndarray:
    """Design a digital Butterworth filter as second-order sections [shape=(n, 6)].

    Parameters
    ----------
    order : int
        Order of the analog prototype; even (one biquad per conjugate pole pair). A
        band-pass of order N has 2N poles, as ``scipy.signal.butter(N, ..., 'bandpass')``.
    cutoff_hz : float or (float, float)
        The -3 dB edge (low-pass) or the two edges (band-pass) [Hz], below fs / 2.
    fs : float
        Sample rate [Hz].
    btype : {'lowpass', 'bandpass'}

    Returns
    -------
    np.ndarray
        Rows ``[b0, b1, b2, 1, a1, a2]``; the gain is in the first row.
    """
    if btype not in _BTYPES:
        raise ParameterError(f'btype={btype!r}: use one of {sorted(_BTYPES)}')
    if not (isinstance(order, (int, np.integer)) and order >= 2 and order % 2 == 0):
        raise ParameterError(f'order={order!r} must be an even integer >= 2, e.g. 4')
    edges = np.atleast_1d(np.asarray(cutoff_hz, dtype=float))
    if (len(edges) != (2 if btype == 'bandpass' else 1) or not np.all(edges > 0)
            or not np.all(edges < fs / 2) or not np.all(np.diff(edges) > 0)):
        want = 'two rising edges' if btype == 'bandpass' else 'one edge'
        raise ParameterError(f'cutoff_hz={cutoff_hz!r} must be {want} in (0, fs/2 = '
                             f'{fs / 2:g}) Hz for a {btype}, e.g. (700, 1300) at 16000 Hz')
    warped = 2.0 * fs * np.tan(np.pi * edges / fs)         # pre-warped analog edges [rad/s]
    m = np.arange(-order + 1, order, 2)
    proto = -np.exp(1j * np.pi * m / (2 * order))         # unit-circle prototype poles
    if btype == 'lowpass':
        poles, n_zeros_at_dc = proto * warped[0], 0
        gain = warped[0] ** order
    else:
        bw, w0 = warped[1] - warped[0], np.sqrt(warped[0] * warped[1])
        half = proto * bw / 2
        root = np.sqrt(half ** 2 - w0 ** 2)
        poles, n_zeros_at_dc = np.concatenate([half + root, half - root]), order
        gain = bw ** order
    z_poles = (2 * fs + poles) / (2 * fs - poles)           # bilinear transform
    gain = float(np.real(gain * (2 * fs) ** n_zeros_at_dc / np.prod(2 * fs - poles)))
    upper = z_poles[z_poles.imag > 0]
    if 2 * len(upper) != len(z_poles):
        raise ParameterError(f'cutoff_hz={cutoff_hz!r} gives real poles at fs={fs:g} Hz; '
                             'narrow the band')
    upper = upper[np.argsort(np.angle(upper), kind='stable')]
    sos = np.zeros((len(upper), 6))
    # zeros: at z = -1 (from infinity) and, for the band-pass, at z = +1 (from s = 0); a
    # band-pass section takes one of each, a low-pass section two at -1
    sos[:, :3] = [1.0, 0.0, -1.0] if btype == 'bandpass' else [1.0, 2.0, 1.0]
    sos[:, 3] = 1.0
    sos[:, 4] = -2.0 * upper.real
    sos[:, 5] = np.abs(upper) ** 2
    sos[0, :3] *= gain
    return sos


def sosfilt(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> tuple:
    """Run second-order sections over x from state zi; return (y, final state).

    Parameters
    ----------
    sos : np.ndarray [shape=(n_sections, 6)]
        From :func:`butter_sos` (or ``scipy.signal.butter(..., output='sos')``).
    x : np.ndarray [shape=(n_samples,)]
        Input samples.
    zi : np.ndarray [shape=(n_sections, 2)]
        State carried from the previous call (zeros at the start); not modified.
    """
    y = np.array(x, dtype=np.float64).reshape(-1)
    z = np.array(zi, dtype=np.float64)
    _sosfilt_inplace(np.ascontiguousarray(sos, dtype=np.float64), y, z)
    return y, z


@kernel('f8[:,::1], f8[::1], f8[:,::1]')
def _sosfilt_inplace(sos, y, z):
    """Filter y in place through every section (direct form II transposed), updating z."""
    for s in range(sos.shape[0]):
        b0, b1, b2 = sos[s, 0], sos[s, 1], sos[s, 2]
        a1, a2 = sos[s, 4], sos[s, 5]
        z0, z1 = z[s, 0], z[s, 1]
        for i in range(y.shape[0]):
            xi = y[i]
            yi = b0 * xi + z0
            z0 = b1 * xi - a1 * yi + z1
            z1 = b2 * xi - a2 * yi
            y[i] = yi
        z[s, 0], z[s, 1] = z0, z1
