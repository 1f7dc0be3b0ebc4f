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

"""Incremental (streaming) explicit-duration Viterbi with a bounded commit lag (eq. 17).

The recursion of :meth:`gesture_synth.model.hsmm.HSMM.decode` is kept over a sliding window of
D_max + 1 frames in ring buffers (memory and per-frame cost do not grow with the stream;
frame indices are absolute). After each frame the survivor paths are scanned: every open
phrase (state j, started at s) that can still go on. Each one's back-pointer chain is
summarised by its *root*, the first phrase after the committed boundary c. When all
survivors share the root, that phrase is on every path that can still become optimal, so
it is committed (survivor-path convergence); it never changes afterwards.

When the lag bound forces a decision (frames older than ``lag_frames`` still uncommitted),
the best survivor (right-censored score) among those that can meet the bound is chosen and
its phrases are committed up to its first boundary at least lag/2 frames old (or all of its
closed phrases); the recursion is then constrained (entries at the
new boundary may only come from the committed phrase) and replayed over the window, so the
future stays consistent with the commitment. If every survivor is still inside one long
open phrase, the best way to end a phrase exactly now is committed instead.

With ``lag_frames >= T`` nothing is forced and ``pushes + flush`` equals ``HSMM.decode``
exactly: both run the same numba kernels on the same ring layout.
"""

import logging

import numpy as np

from gesture_synth.model import _hsmm_kernels as _k
from gesture_synth.errors import DecodingError, ParameterError

logger = logging.getLogger(__name__)


class IncrementalDecoder:
    """Commit gesture phrases from a stream of prosody labels with at most lag_frames delay.

    Parameters
    ----------
    model : HSMM
        The gesture model.
    lag_frames : int
        Every frame is committed at most this many frames after it was pushed (0: at once).
        Use a value >= the stream length for the exact offline answer.
    right_censored : bool
        How :meth:`flush` scores the last phrase (see :meth:`HSMM.decode`).
    """

    def __init__(self, model, lag_frames: int, *, right_censored: bool = False):
        from gesture_synth.model.hsmm import HSMM
        if not isinstance(model, HSMM):
            raise ParameterError(f'model must be an HSMM, got {type(model).__name__}.')
        lag = int(lag_frames)
        if lag != lag_frames or lag < 0:
            raise ParameterError(f'lag_frames must be an int >= 0, got {lag_frames!r}.')
        self.model = model
        self.lag_frames = lag
        self.right_censored = bool(right_censored)
        self.reset()

    def reset(self) -> None:
        """Forget the stream; the next push is frame 0 of a new utterance."""
        h = self.model
        m, d = h.n_states, h.d_max
        self._R = r = d + 1
        self._Rb = rb = 2 * r
        self._C = np.zeros(m)
        self._lz = np.zeros(m, dtype=np.int64)
        self._G = np.full((m, 2 * r), -np.inf)
        self._C_r = np.zeros((rb, m))
        self._lz_r = np.zeros((rb, m), dtype=np.int64)
        self._psi = np.full((rb, m), -np.inf)
        self._dur = np.zeros((rb, m), dtype=np.int64)
        self._prev = np.full((rb, m), -1, dtype=np.int64)
        self._rootP = np.full((rb, m), _k.ROOT_DEAD, dtype=np.int64)
        self._rootE = np.full((rb, m), _k.ROOT_DEAD, dtype=np.int64)
        _k.enter_start(h.log_pi, self._G, r, self._prev[0])
        _k.roots_at(0, 0, -1, r, rb, m, self._dur, self._prev, self._G, self._rootP,
                    self._rootE)
        self._t = 0          # frames pushed
        self._c = 0          # committed boundary: frames < c are committed
        self._qc = -1        # state of the last committed phrase
        self._best = None    # (s, j) of the best survivor
        self._dead = False

    @property
    def n_pushed(self) -> int:
        """Frames pushed so far."""
        return self._t

    @property
    def committed_frames(self) -> int:
        """Frames committed so far (committed phrases tile 0..committed_frames-1)."""
        return self._c

    # ------------------------------------------------------------------ stream
    def push(self, label: int) -> list:
        """Add one prosody label; return the phrases this frame lets us commit, in order.

        Returns
        -------
        list of (state, start_frame, n_frames)

        Raises
        ------
        DecodingError
            If the stream so far can no longer be continued by any path of positive
            probability (raised at the first frame that cannot be explained).
        """
        h = self.model
        lab = int(label)
        if lab != label or not 0 <= lab < h.n_labels:
            raise ParameterError(f'label must be an int in [0, {h.n_labels}), got {label!r}.')
        if self._dead:
            raise DecodingError(f'No gesture phrase sequence of positive probability explains '
                                f'the prosody labels up to frame {self._t}.')
        self._t += 1
        t = self._t
        if t - max(0, min(self._c, t - h.d_max)) + 1 > self._Rb:
            self._grow()
        out = []
        scan = self._push_kernel(lab, t)
        while scan[0] >= 0:                       # every survivor agrees on a phrase
            e, q = divmod(int(scan[0]), h.n_states)
            out.append(self._commit(q, e))
            self._roots()
            scan = self._scan()
        if scan[1] == 0:
            self._dead = True
            self._best = None
            return out
        self._best = (int(scan[2]), int(scan[3]))
        if self._c < t - self.lag_frames:
            out.extend(self._force(scan))
        return out

    _RING = ('_C_r', '_lz_r', '_psi', '_dur', '_prev', '_rootP', '_rootE')

    def _grow(self) -> None:
        """Double the back-pointer rings (the uncommitted span outgrew them)."""
        old, new = self._Rb, 2 * self._Rb
        u = np.arange(max(0, min(self._c, self._t - self.model.d_max)), self._t)
        for name in self._RING:
            a = getattr(self, name)
            b = np.empty((new,) + a.shape[1:], dtype=a.dtype)
            b[u % new] = a[u % old]
            setattr(self, name, b)
        self._Rb = new
        logger.debug('incremental decoder: back-pointer ring grown to %d frames', new)

    def _push_kernel(self, lab: int, t: int):
        h = self.model
        return _k.push(lab, t, self._c, self._qc, h.log_b_finite, h.b_zero, h.ldr, h.lsr,
                       h.log_A, self._C, self._lz, self._C_r, self._lz_r, self._G, self._R,
                       self._Rb, self._psi, self._dur, self._prev, self._rootP, self._rootE,
                       self._t - self.lag_frames)

    def _scan(self):
        return _k.survivors(self._t, self._c, self._C, self._lz, self._G, self._R, self._Rb,
                            self.model.lsr, self._rootE, self._t - self.lag_frames)

    def _roots(self) -> None:
        _k.roots_forward(self._c, self._qc, self._t, self._R, self._Rb, self.model.n_states,
                         self._dur, self._prev, self._G, self._rootP, self._rootE)

    def _commit(self, q: int, e: int) -> tuple:
        seg = (q, self._c, e - self._c)
        self._c, self._qc = e, q
        return seg

    def _chain(self, s: int, j: int) -> list:
        """Phrases (state, start, end) of the survivor (s, j) from c up to s, in order."""
        R, out = self._Rb, []
        u = s
        while u > self._c:
            i = int(self._prev[u % R, j])
            start = u - int(self._dur[u % R, i])
            out.append((i, start, u))
            u, j = start, i
        return out[::-1]

    def _force(self, scan) -> list:
        """Meet the lag bound: commit the best survivor's phrases up to frame t - lag."""
        h, t, R, Rb = self.model, self._t, self._R, self._Rb
        # commit up to half the lag (not just the bound) so that forcing, and its replay of
        # the window, happens at most every lag/2 frames: amortised O(M·D) a frame
        target = t - min(self.lag_frames // 2, h.d_max)
        rs, rj = int(scan[5]), int(scan[6])
        out = []
        if rs >= 0:
            chain = self._chain(rs, rj)
            for i, start, end in chain:
                out.append(self._commit(i, end))
                if end >= target:
                    break
            e, q = self._c, self._qc
            k = e % Rb
            self._psi[k, :] = np.where(np.arange(h.n_states) == q, self._psi[k, q], -np.inf)
            _k.enter(e, self._C_r[k], self._psi[k], h.log_A, self._G, R, self._prev[k])
            _k.replay(e, t, self._c, q, h.ldr, h.log_A, self._C_r, self._lz_r, self._G, R, Rb,
                      self._psi, self._dur, self._prev, self._rootP, self._rootE)
        else:
            s, j, v = _k.closures(t, self._c, self._C, self._lz, self._G, R, h.ldr)
            if s < 0:
                self._dead = True
                raise DecodingError(f'The lag bound of {self.lag_frames} frames cannot be met '
                                    f'at frame {t}: no phrase of positive probability can end '
                                    'here; use a larger lag_frames.')
            for i, start, end in self._chain(int(s), int(j)):
                out.append(self._commit(i, end))
            out.append(self._commit(int(j), t))
            k = t % Rb
            self._psi[k, :] = -np.inf
            self._psi[k, j] = v
            self._dur[k, :] = 0
            self._dur[k, j] = t - s
            _k.enter(t, self._C, self._psi[k], h.log_A, self._G, R, self._prev[k])
            self._roots()
        scan = self._scan()
        while scan[0] >= 0:
            e, q = divmod(int(scan[0]), h.n_states)
            out.append(self._commit(q, e))
            self._roots()
            scan = self._scan()
        self._best = (int(scan[2]), int(scan[3])) if scan[1] else None
        return out

    @property
    def tentative(self):
        """The best path's oldest uncommitted phrase, ``(state, start, n_so_far)``, or None.

        n_so_far is its length up to the last pushed frame (the full length if the best path
        already ends it). It may still change; committed phrases never do.
        """
        if self._best is None or self._t == self._c:
            return None
        s, j = self._best
        chain = self._chain(s, j)
        if chain:
            i, start, end = chain[0]
            return (i, start, end - start)
        return (j, s, self._t - s)

    @property
    def tentative_path(self) -> list:
        """The best path's uncommitted phrases, ``[(state, start, n_frames), ...]``, in order.

        They tile frames ``committed_frames .. n_pushed - 1``; the last one is still open
        (its n_frames counts up to the last pushed frame), or has just been closed at the
        last pushed frame when the best path's next phrase has not started yet. Empty when
        nothing is uncommitted. All of it may still change; ``tentative`` is its first
        element.
        """
        return self.tentative_since(self._c)

    def tentative_since(self, frame: int) -> list:
        """Return the tail of :attr:`tentative_path` that covers the frames from ``frame`` on.

        Only the back-pointers after ``frame`` are followed, so asking for the phrase
        under a playback cursor a short lag behind the stream costs O(1) phrases.
        """
        if self._best is None or self._t == self._c:
            return []
        s, j = self._best
        R, path = self._Rb, [(j, s, self._t - s)] if s < self._t else []
        u = s
        while u > max(self._c, frame):
            i = int(self._prev[u % R, j])
            start = u - int(self._dur[u % R, i])
            path.append((i, start, u - start))
            u, j = start, i
        return path[::-1]

    def flush(self) -> list:
        """End the stream: return the remaining phrases of the best path, then reset.

        Raises
        ------
        DecodingError
            If no path of positive probability explains the stream.
        """
        h, t, R = self.model, self._t, self._R
        if t == self._c:
            self.reset()
            return []
        k = t % self._Rb
        if self.right_censored:
            psi = np.empty(h.n_states)
            dur = np.zeros(h.n_states, dtype=np.int64)
            _k.durations(t, self._c, self._C, self._lz, self._G, R, h.lsr, psi, dur)
        else:
            psi, dur = self._psi[k], self._dur[k]
        j = int(np.argmax(psi))
        if not np.isfinite(psi[j]):
            self.reset()
            raise DecodingError(f'No gesture phrase sequence of positive probability explains '
                                f'the {t} prosody labels of this stream.')
        s = t - int(dur[j])
        out = [self._commit(i, end) for i, start, end in self._chain(s, j)]
        out.append(self._commit(j, t))
        self.reset()
        return out
