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
boundaries). The correction only touches the new phrase, so the builder can append phrase
after phrase while the earlier ones are already playing. A slew limit (no step larger than
the largest step in the pool's own motion) and the pool's joint ranges bound the result.
"""

import math

import numpy as np

from gesture_synth.errors import ParameterError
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
        self._piece = None           # the phrase :meth:`extend` realises (live timing)
        self._table, self._table_key = None, None     # blend weights, and their parameters

    def append(self, frames: np.ndarray, start_s: float, duration_s: float,
               label: int = -1) -> Trajectory:
        """Realise one phrase over [start_s, start_s + duration_s) and return the new samples.

        Phrases must come in time order; a gap before ``start_s`` is filled by holding the
        last pose.
        """
        end_index = int(np.ceil((start_s + duration_s) * self.fps - 1e-9))
        idx = np.arange(self.next_index, max(end_index, self.next_index))
        t = idx / self.fps
        if len(idx) == 0:
            return self._empty()
        rel = np.clip(t - start_s, 0.0, None)
        out = warp_phrase(np.asarray(frames, dtype=float), rel, duration_s)
        if self.last is not None:
            out = self._join(out)
        out = self._bound(out)
        self.next_index = int(idx[-1]) + 1
        self.last = out[-1].copy()
        return Trajectory(self.channel_names, t, out, np.full(len(t), label, dtype=int))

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
                turns = np.round((self.last - out[0]) / (2 * np.pi))
                piece['join'] = (turns, self.last - (out[0] + 2 * np.pi * turns), idx[0])
        turns, gap, k0 = piece['join']
        if k0 is None:
            out = self._bound(out)
        else:
            out = out + 2 * np.pi * turns
            out = self._bound(out + self._blend(idx - k0)[:, None] * gap[None, :])
        self.next_index = int(idx[-1]) + 1
        self.last = out[-1].copy()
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

    def _join(self, out: np.ndarray) -> np.ndarray:
        """Shift by whole turns to continue the last pose, then blend the jump away."""
        turns = np.round((self.last - out[0]) / (2 * np.pi))
        out = out + 2 * np.pi * turns
        gap = self.last - out[0]
        w = blend_weights(len(out), int(round(self.smooth_s * self.fps)),
                          self.tau_s * self.fps)
        return out + w[:, None] * gap[None, :]

    def _bound(self, out: np.ndarray) -> np.ndarray:
        """Apply the slew limit (relative to the last emitted sample) and the joint ranges."""
        if self.limits is not None:
            out = np.clip(out, self.limits[0], self.limits[1])
        if self.max_step is None:
            return out
        return slew_limit(out, self.max_step, self.last)

    def _empty(self) -> Trajectory:
        return Trajectory(self.channel_names, np.zeros(0), np.zeros((0, len(self.channel_names))))
