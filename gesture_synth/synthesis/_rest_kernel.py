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

"""Numba kernel of the hold filter (:class:`gesture_synth.synthesis.pauses.RestFilter`).

The filter is a recursion (y_k needs y_{k−1}, and the pause speed bound needs the running
sums of the speech's speeds), so it cannot be vectorised. As a Python loop it took 2.2 s of
the hour of speech (``benchmarks/bench_long_input.py``). This kernel does the loop's
arithmetic in the loop's order; the speeds |x_k − x_{k−1}| come in precomputed by numpy
(a stacked ``np.matmul``: per row the BLAS dot that ``step @ step`` is), so the output is
bit-identical (``test/test_pauses.py`` checks it against the loop).

The running state travels in two small arrays, so that a stream fed chunk by chunk (the
live timing) continues exactly where the last chunk stopped:
``sums = [speech_sum, speech_sq, pause_sq]`` and ``counts = [speech_n, pause_n]``.
"""

import math

import numpy as np

from gesture_synth.kernels import kernel


@kernel()
def _factor(speed, gate, pause_gain, pause_energy, use_energy, sums, counts):
    """Return f_k of the pauses module docstring and update the running sums."""
    if gate >= 1.0:
        sums[0] += speed
        sums[1] += speed * speed
        counts[0] += 1
    if not use_energy:
        cap = pause_gain * sums[0] / max(counts[0], 1)
        return 1.0 if speed <= cap else cap / speed
    if gate < 1.0:
        sums[2] += speed * speed
        counts[1] += 1
    if sums[2] <= 0.0:
        return 1.0 if counts[0] else 0.0
    wanted = pause_energy * sums[1] / max(counts[0], 1)
    return min(1.0, math.sqrt(wanted * counts[1] / sums[2]))


@kernel('f8[:,::1], f8[::1], f8[::1], f8[::1], f8[::1], f8, f8, f8, b1, f8[::1], i8[::1]')
def hold_kernel(x, gate, speeds, prev_plan, prev_out, c, pause_gain, pause_energy, use_energy,
                sums, counts):
    """Filter planned samples ``x`` [shape=(n, m)] that follow samples already filtered.

    ``prev_plan`` and ``prev_out`` [shape=(m,)] are the last planned and output samples
    x_{−1}, y_{−1}; ``speeds[k]`` = |x_k − x_{k−1}|; ``c`` is the pull's gain per sample;
    ``use_energy`` picks the energy bound ρ = ``pause_energy`` over the speed bound g₀ =
    ``pause_gain``. Returns y [shape=(n, m)]; ``sums`` and ``counts`` are updated in place.
    """
    n, m = x.shape
    out = np.empty((n, m))
    y = prev_out.copy()
    for k in range(n):
        f = _factor(speeds[k], gate[k], pause_gain, pause_energy, use_energy, sums, counts)
        g = f + (1.0 - f) * gate[k]
        pull = (1.0 if gate[k] >= 1.0 else 0.0) * c
        for j in range(m):
            step = x[k, j] - (x[k - 1, j] if k > 0 else prev_plan[j])
            pred = y[j] + g * step
            y[j] = pred + pull * (x[k, j] - pred)
            out[k, j] = y[j]
    return out


@kernel('f8[::1], f8, f8, i8')
def window_levels(log_env, rate, fps, n):
    """:func:`~gesture_synth.audio.speech_activity.log_envelope_levels` from sample 0.

    The same arithmetic in the same order (the prefix sums accumulate left to right, as
    ``np.cumsum`` does), so the levels are bit-identical; ``log_env`` must not be empty.
    The live rest stage takes them over its whole window at every 25 ms frame, where
    numpy's dozen small calls cost ~50 µs a frame (bench_streaming).
    """
    size = len(log_env)
    csum = np.empty(size + 1)
    csum[0] = 0.0
    for i in range(size):
        csum[i + 1] = csum[i] + log_env[i]
    out = np.empty(n)
    lo_edge = min(math.ceil(0.0 * rate / fps - 1e-9), size)
    for k in range(n):
        hi_edge = min(math.ceil((k + 1) * rate / fps - 1e-9), size)
        lo, hi = min(lo_edge, size - 1), min(max(hi_edge, lo_edge + 1), size)
        out[k] = (csum[hi] - csum[lo]) / (hi - lo)
        lo_edge = hi_edge
    return out


@kernel('f8[::1], f8, f8[::1], f8, f8, i8, b1')
def stream_gate(levels, threshold, times, hop_s, ramp_s, min_frames, speech_starts):
    """Return the rest gate at ``times`` of the samples whose ``levels`` are given.

    :func:`~gesture_synth.synthesis.pauses.rest_gate` of
    :func:`~gesture_synth.audio.speech_activity.pause_mask` of ``levels > threshold``,
    bit-identical (each time lies in at most one pause, and its ramps are the same
    expressions), without building the mask of the whole window: the live rest stage asks
    for the gate of a sample or two at every 25 ms frame.
    """
    n = len(levels)
    gate = np.ones(len(times))
    a = 0
    while a < n:
        if levels[a] > threshold:
            a += 1
            continue
        b = a
        while b < n and not levels[b] > threshold:
            b += 1
        if b - a >= min_frames:
            t0, t1 = a * hop_s, b * hop_s
            for i in range(len(times)):
                tt = times[i]
                if t0 <= tt < t1:
                    down = 0.0
                    if not (a == 0 and speech_starts):
                        down = min(max(1.0 - (tt - t0) / ramp_s, 0.0), 1.0)
                    up = min(max(1.0 - (t1 - tt) / ramp_s, 0.0), 1.0)
                    gate[i] = min(gate[i], max(down, up))
        a = b
    return gate
