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

"""Numba kernel of the slew limit (:func:`gesture_synth.motion.trajectory.slew_limit`).

Each sample moves from the previous output by at most ``max_step`` per channel, so sample k
needs sample k−1's output: a recursion that numpy cannot vectorise. As a Python loop of
``np.clip`` calls it took 2.1 s of the hour of speech (``benchmarks/bench_long_input.py``,
225,000 calls); here it is one pass over plain float64 arrays, with the arithmetic of that
loop (d = x_k − y_{k−1}, clipped, then y_k = y_{k−1} + d), so the output is bit-identical.
"""

import numpy as np

from gesture_synth.kernels import kernel


@kernel('f8[:,::1], f8[::1], f8[::1]')
def slew_kernel(frames: np.ndarray, max_step: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """Return y with y_k = y_{k−1} + clip(x_k − y_{k−1}, −max_step, max_step), y_{−1} = prev.

    ``frames`` [shape=(n, c)], ``max_step`` and ``prev`` [shape=(c,)], all float64. A NaN
    difference stays NaN, as in ``np.clip``.
    """
    n, c = frames.shape
    out = np.empty((n, c))
    y = prev.copy()
    for k in range(n):
        for j in range(c):
            d = frames[k, j] - y[j]
            if not np.isnan(d):     # np.clip's order: max(d, lo), then min(., hi)
                lo = -max_step[j]
                d = d if d > lo else lo
                d = d if d < max_step[j] else max_step[j]
            y[j] = y[j] + d
            out[k, j] = y[j]
    return out
