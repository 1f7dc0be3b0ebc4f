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


"""From chosen gesture phrases to one continuous joint trajectory (§5, after unit selection).

Each chosen phrase is time-warped to its decoded duration, shifted by whole turns so that it
continues the previous phrase without a 2π jump, and blended into it over a short window by
an exponentially decaying correction (the paper's exponential smoothing at phrase
boundaries). The correction is the jump from where the motion would be one sample on, had
it gone on with its last step, to the new phrase's first sample, so a join never holds the
last pose for a sample. (Joined to the last pose itself, as before, a join stood still for
one sample, and a recording cut into its own phrases and joined back at their recorded
times came out with 5-9 % more kinetic-energy peaks than it has: benchmarks/bench_joins.py.)
The correction only touches the new phrase, so the builder can append phrase after phrase
while the earlier ones are already playing. A slew limit (no step larger than the largest
step in the pool's own motion) and the pool's joint ranges bound the result.
"""

import math

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.kernels import kernel
from gesture_synth.motion.trajectory import slew_limit, Trajectory


def warp_phrase(frames: np.ndarray, times_rel: np.ndarray, duration_s: float) -> np.ndarray:
    """Resample a phrase to fill ``duration_s`` seconds (linear time warp).

    Parameters
    ----------
    frames : np.ndarray [shape=(n, n_channels), rad]
        The phrase as recorded.
    times_rel : np.ndarray [shape=(m,), s]
        Output sample times relative to the phrase start, in [0, duration_s).
    duration_s : float
        Decoded phrase duration κ_l [s].

    Returns
    -------
    np.ndarray [shape=(m, n_channels), rad]
    """
    n = len(frames)
    pos = np.clip(times_rel / duration_s * n - 0.5, 0.0, n - 1.0)
    lo = np.floor(pos).astype(int)
    hi = np.minimum(lo + 1, n - 1)
    w = (pos - lo)[:, None]
    return frames[lo] * (1 - w) + frames[hi] * w


def blend_weights(n: int, window: int, tau: float) -> np.ndarray:
    """Exponentially decaying weights, 1 at the boundary and exactly 0 from ``window`` on."""
    k = np.arange(n, dtype=float)
    if window <= 0:
        return np.zeros(n)
    floor = np.exp(-window / tau)
    w = (np.exp(-k / tau) - floor) / (1.0 - floor)
    w[k >= window] = 0.0
    return w


class TrajectoryBuilder:
    """Appends warped, smoothed phrases to an output trajectory on a fixed sample grid.

    Parameters
    ----------
    channel_names : list of str
        Angle channels of the output.
    fps : float
        Output sample rate [samples/s]; sample k is at time k / fps.
    smooth_s : float
        Length of the blending window after each boundary [s].
    tau_s : float
        Time constant of the exponential blend [s].
    max_step : np.ndarray [shape=(n_channels,), rad], optional
        Largest change allowed between consecutive samples (slew limit).
    limits : tuple of np.ndarray, optional
        Per-channel (low, high) that every output sample is clamped into [rad].
    """

    def __init__(self, channel_names, fps: float, *, smooth_s: float = 0.4,
                 tau_s: float = 0.12, max_step=None, limits=None):
        if fps <= 0 or smooth_s < 0 or tau_s <= 0:
            raise ParameterError(f'Need fps > 0, smooth_s >= 0, tau_s > 0; got {fps}, '
                                 f'{smooth_s}, {tau_s}.')
        self.channel_names = list(channel_names)
        self.fps, self.smooth_s, self.tau_s = float(fps), float(smooth_s), float(tau_s)
        self.max_step = None if max_step is None else np.asarray(max_step, dtype=float)
        self.limits = limits
        self.next_index = 0          # index of the next output sample
        self.last = None             # last sample emitted [n_channels]
        self.last_step = None        # last minus the sample before it (None: not two yet)
        self._piece = None           # the phrase :meth:`extend` realises (live timing)
        self._table, self._table_key = None, None     # blend weights, and their parameters
        self._cached = {}            # limits, max_step per channel: key -> (source, array)

    def append(self, frames: np.ndarray, start_s: float, duration_s: float,
               label: int = -1) -> Trajectory:
        """Realise one phrase over [start_s, start_s + duration_s) and return the new samples.

        Phrases must come in time order; a gap before ``start_s`` is filled with the
        phrase's first pose, which the join's blend reaches from the last sample. The warp
        (:func:`warp_phrase`), the join (module docstring) and the bounds (:meth:`_bound`)
        run in one kernel, :func:`_realise_kernel`, to the bit as those
        numpy steps: about 30 numpy calls a phrase were 0.3 s of the offline hour's
        2177 phrases (issue 22).
        """
        frames = np.ascontiguousarray(frames, dtype=float)
        if not (duration_s > 0 and math.isfinite(duration_s) and math.isfinite(start_s)
                and frames.ndim == 2 and len(frames)
                and frames.shape[1] == len(self.channel_names)):
            raise ParameterError(f'append needs a phrase of shape (n >= 1, '
                                 f'{len(self.channel_names)}) and a finite start and '
                                 f'duration > 0; got shape {frames.shape}, start_s = '
                                 f'{start_s!r}, duration_s = {duration_s!r}.')
        end_index = math.ceil((start_s + duration_s) * self.fps - 1e-9)     # np.ceil's
        if end_index <= self.next_index:
            return self._empty()
        t = np.arange(self.next_index, end_index) / self.fps
        joined, bounded, slewed = (self.last is not None, self.limits is not None,
                                   self.max_step is not None)
        c = len(self.channel_names)
        last = np.ascontiguousarray(self.last, dtype=float) if joined else _NO_LAST
        out = _realise_kernel(frames, t, float(start_s), float(duration_s), last,
                              self._step(c) if joined else _NO_LAST, joined,
                              self._blend_table(),
                              self._limit(0, c) if bounded else _NONE,
                              self._limit(1, c) if bounded else _NONE, bounded,
                              self._step_limit(c) if slewed else _NONE, slewed)
        self.next_index = end_index
        self._emitted(out)
        return Trajectory(self.channel_names, t, out, np.full(len(t), label, dtype=int))

    def _step(self, n: int) -> np.ndarray:
        """Return the last emitted step as contiguous float64s (zeros before two samples)."""
        if self.last_step is None:
            return np.zeros(n)
        return np.ascontiguousarray(self.last_step, dtype=float)

    def _target(self) -> np.ndarray:
        """Return where the motion would be one sample on with its last step: a join's aim."""
        return self.last + self._step(len(self.last))

    def _emitted(self, out: np.ndarray) -> None:
        """Remember the last sample of ``out`` (just emitted) and the step that reached it."""
        if len(out) >= 2:
            self.last_step = out[-1] - out[-2]
        elif self.last is not None:
            self.last_step = out[-1] - self.last
        self.last = out[-1].copy()

    def _limit(self, k: int, n: int) -> np.ndarray:
        """Return ``limits[k]`` as one float64 per channel, contiguous (as the kernel takes it)."""
        return self._per_channel(('limit', k), self.limits[k], n)

    def _step_limit(self, n: int) -> np.ndarray:
        """Return ``max_step`` as one float64 per channel, contiguous."""
        return self._per_channel('step', self.max_step, n)

    def _per_channel(self, key, value, n: int) -> np.ndarray:
        """Return ``value`` as ``n`` contiguous, read-only float64s, made once per object.

        Read-only whatever ``value`` is, as :data:`_NONE` is: numba's JIT compiles a form
        for each array type it is given, and the warm-up must meet the types that a
        synthesis passes (``test/test_cold_start.py``).
        """
        source, got = self._cached.get(key, (None, None))
        if source is not value:
            got = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
            got.flags.writeable = False
            self._cached[key] = value, got
        return got

    # -- progressive realisation (live timing) ------------------------------------------
    def begin(self, frames: np.ndarray, start_s: float, duration_s: float,
              label: int = -1) -> None:
        """Make a phrase the current piece, realised sample by sample by :meth:`extend`.

        ``begin`` then ``extend(start_s + duration_s)`` gives exactly what :meth:`append`
        gives; the difference is that the samples can be taken out a few at a time while the
        phrase's end is still uncertain (see :meth:`rewarp`). Samples before ``next_index``
        (already emitted) are never touched: the piece joins the last emitted sample with
        the usual whole-turn shift and exponential blend at its first emitted sample.
        """
        if duration_s <= 0:
            raise ParameterError(f'duration_s must be > 0, got {duration_s!r}.')
        self._piece = {'frames': np.asarray(frames, dtype=float), 'a': float(start_s),
                       'dur': float(duration_s), 'u0': 0.0, 'label': int(label),
                       'join': None}

    def rewarp(self, end_s: float) -> None:
        """Move the current piece's end to ``end_s`` [s] from the next sample on.

        The warp becomes piecewise linear: from the next sample's time the rest of the unit
        is spread over what is left until ``end_s``, starting where the unit is now, so
        the pose goes on without a jump (only its speed changes) and the running boundary
        blend continues unchanged.
        """
        piece = self._piece
        t = self.next_index / self.fps
        if end_s <= t:
            raise ParameterError(f'end_s = {end_s!r} s is not after the next sample at {t} s.')
        piece['u0'] = float(self._position(np.array([t]))[0])
        piece['a'], piece['dur'] = t, float(end_s) - t

    def extend(self, until_s: float) -> Trajectory:
        """Emit the current piece's samples at times before ``until_s`` [s]; return them."""
        piece = self._piece
        end_index = math.ceil(until_s * self.fps - 1e-9)     # np.ceil's, as an int
        idx = np.arange(self.next_index, max(end_index, self.next_index))
        if piece is None or len(idx) == 0:
            return self._empty()
        t = idx / self.fps
        out = self._piece_frames(self._position(t))
        if piece['join'] is None:             # first samples: join the last emitted one
            if self.last is None:             # the stream's first piece, as append: free
                piece['join'] = None, None, None
            else:
                target = self._target()
                turns = np.round((target - out[0]) / (2 * np.pi))
                piece['join'] = (turns, target - (out[0] + 2 * np.pi * turns), idx[0])
        turns, gap, k0 = piece['join']
        if k0 is None:
            out = self._bound(out)
        else:
            out = out + 2 * np.pi * turns
            out = self._bound(out + self._blend(idx - k0)[:, None] * gap[None, :])
        self.next_index = int(idx[-1]) + 1
        self._emitted(out)
        return Trajectory(self.channel_names, t, out,
                          np.full(len(t), piece['label'], dtype=int))

    def _position(self, t: np.ndarray) -> np.ndarray:
        """Return the current piece's unit position (frames, 0..n) at times ``t`` [s]."""
        p = self._piece
        n = len(p['frames'])
        # np.maximum, not np.clip (a third of extend's cost): the same for t - a != -0.0
        rel = np.maximum(t - p['a'], 0.0)
        return p['u0'] + rel / p['dur'] * (n - p['u0'])

    def _piece_frames(self, u: np.ndarray) -> np.ndarray:
        """Interpolate the current piece's frames at unit positions ``u`` (as warp_phrase)."""
        frames = self._piece['frames']
        n = len(frames)
        if len(u) == 1:                       # the live timing's usual sample: as scalars
            pos = min(max(float(u[0]) - 0.5, 0.0), n - 1.0)
            lo = int(pos)
            w = pos - lo
            return (frames[lo] * (1 - w) + frames[min(lo + 1, n - 1)] * w)[None, :]
        pos = np.minimum(np.maximum(u - 0.5, 0.0), n - 1.0)    # np.clip's, u - 0.5 != -0.0
        lo = pos.astype(int)                                  # pos >= 0: floor
        hi = np.minimum(lo + 1, n - 1)
        w = (pos - lo)[:, None]
        return frames[lo] * (1 - w) + frames[hi] * w

    def _blend(self, k: np.ndarray) -> np.ndarray:
        """Return the weights of :func:`blend_weights` at sample offsets ``k >= 0`` from the join.

        Looked up in a table of the window's weights (each the formula's value, taken
        once), not recomputed: the live timing asks for a sample or two at a time.
        """
        table = self._blend_table()
        return table[np.minimum(k, len(table) - 1)]

    def _blend_table(self) -> np.ndarray:
        """Return the blend weights at offsets 0..window, the last one 0 (past the window)."""
        key = (self.smooth_s, self.tau_s, self.fps)
        if self._table_key != key:
            window = max(int(round(self.smooth_s * self.fps)), 0)
            table = np.zeros(window + 1)
            if window > 0:
                tau = self.tau_s * self.fps
                floor = np.exp(-window / tau)
                k = np.arange(window, dtype=float)
                table[:window] = (np.exp(-k / tau) - floor) / (1.0 - floor)
            self._table, self._table_key = table, key
        return self._table

    def _bound(self, out: np.ndarray) -> np.ndarray:
        """Apply the slew limit (relative to the last emitted sample) and the joint ranges."""
        if self.limits is not None:
            out = np.clip(out, self.limits[0], self.limits[1])
        if self.max_step is None:
            return out
        return slew_limit(out, self.max_step, self.last)

    def _empty(self) -> Trajectory:
        return Trajectory(self.channel_names, np.zeros(0), np.zeros((0, len(self.channel_names))))


#: Empty arrays where :func:`_realise_kernel` is told that a step is off: read-only as the
#: bounds it stands for (:meth:`TrajectoryBuilder._per_channel`), and writeable as the last
#: sample (a copy) is, so that the JIT form meets one array type per argument.
_NONE = np.zeros(0)
_NONE.flags.writeable = False
_NO_LAST = np.zeros(0)


@kernel('f8[:,::1], f8[::1], f8, f8, f8[::1], f8[::1], b1, f8[::1], f8[::1], f8[::1], b1, '
        'f8[::1], b1',
        readonly=('frames', 't', 'last', 'step', 'table', 'low', 'high', 'max_step'))
def _realise_kernel(frames, t, start_s, duration_s, last, step, joined, table, low, high,
                    bounded, max_step, slewed):
    """Return one phrase realised at the sample times ``t`` [shape=(len(t), n_channels)].

    The steps of :meth:`TrajectoryBuilder.append`, each with the arithmetic of its numpy
    form, in its order, so that the result is theirs to the bit (``test/test_animation.py``
    keeps that form): the warp of :func:`warp_phrase` at times ``max(t − start_s, 0)``;
    if ``joined``, the join to the last sample ``last`` moved on by its last step ``step``
    (the aim a = last + step; the whole-turn shift 2π·np.round((a − out[0]) / 2π), np.rint
    here; then the gap a − out[0] blended away by the weights ``table``,
    :meth:`TrajectoryBuilder._blend_table`, which gives :func:`blend_weights` to the bit);
    if ``bounded``, ``np.clip`` into [``low``, ``high``] per channel (NaN stays, then
    max(x, low), then min(., high), as numpy's clip against per-channel bounds); if
    ``slewed``, the slew limit of :func:`~gesture_synth.motion._slew_kernel.slew_kernel`
    from ``last`` (or the first sample).
    """
    n, c = frames.shape
    m = t.shape[0]
    out = np.empty((m, c))
    top = n - 1.0
    for i in range(m):
        rel = t[i] - start_s
        if rel <= 0.0:                  # np.clip(t - start_s, 0, None): np.maximum's +0
            rel = 0.0
        pos = rel / duration_s * n - 0.5
        if pos == pos:                  # np.clip(pos, 0, n - 1)
            pos = pos if pos > 0.0 else 0.0
            pos = pos if pos < top else top
        lo = int(np.floor(pos))
        hi = min(lo + 1, n - 1)
        w = pos - lo
        for j in range(c):
            out[i, j] = frames[lo, j] * (1 - w) + frames[hi, j] * w
    if joined:
        two_pi = 2 * np.pi
        last_w = table.shape[0] - 1
        shift = np.empty(c)
        gap = np.empty(c)
        for j in range(c):
            aim = last[j] + step[j]
            shift[j] = two_pi * np.rint((aim - out[0, j]) / two_pi)
            gap[j] = aim - (out[0, j] + shift[j])
        for i in range(m):
            b = table[min(i, last_w)]
            for j in range(c):
                out[i, j] = (out[i, j] + shift[j]) + b * gap[j]
    if bounded:
        for i in range(m):
            for j in range(c):
                v = out[i, j]
                if v == v:
                    v = v if v > low[j] else low[j]
                    v = v if v < high[j] else high[j]
                out[i, j] = v
    if slewed:
        y = last.copy() if joined else out[0].copy()
        for i in range(m):
            for j in range(c):
                d = out[i, j] - y[j]
                if not np.isnan(d):
                    lo_step = -max_step[j]
                    d = d if d > lo_step else lo_step
                    d = d if d < max_step[j] else max_step[j]
                y[j] = y[j] + d
                out[i, j] = y[j]
    return out
