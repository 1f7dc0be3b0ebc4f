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

"""Rest when the speaker rests: pauses of the speech and the hold they put on the motion.

Goes beyond the paper (whose HSMM sees pauses only through the prosody labels, and whose
unit selection may place any phrase over a pause): real speakers' arms slow down in pauses
(ZEGGS: kinetic energy in pauses ≥ 0.5 s is 0.05–0.3 of that during speech), and a
synthesis that keeps gesturing through a pause looks detached from the speech.

* **Speech activity and pauses** (:mod:`gesture_synth.audio.speech_activity`): the rhythm
  envelope's level against the speech's own level; pauses are inactive runs of at least
  ``MIN_PAUSE_S``.
* **Rest gate** r ∈ [0, 1] per output sample: 0 inside a pause, ramping down over
  :data:`RAMP_S` after the pause starts (the stroke's follow-through; none for a pause
  that opens the speech) and back up over :data:`RAMP_S` *before* the speech resumes
  (preparation precedes the speech).
* **Pause speed bound**: g₀ is how fast the training speaker's arms move in pauses, relative
  to speech (the ratio of mean joint speeds,
  :func:`gesture_synth.model.training.pause_speed_ratio`, measured at training time and
  kept in the model). In a pause the output may move at most ``v_max = g₀·v̄``, where v̄ is
  the plan's mean speed |x_k − x_{k−1}| over the samples of speech (r = 1) so far: the step
  is scaled by ``f_k = min(1, v_max / |x_k − x_{k−1}|)``, and the speed gain is
  ``g_k = f_k + (1 − f_k)·r_k``. Before any speech v̄ is unknown and v_max = 0: the arms
  wait for the speaker.
* **Hold filter**: ``y_k = p_k + [r_k = 1]·c·(x_k − p_k)`` with ``p_k = y_{k−1} + g_k·(x_k −
  x_{k−1})``: the output follows the planned motion's velocity scaled by g, and once the
  speech has resumed (r = 1) it is pulled back to the planned pose with time constant
  :data:`PULL_S`, so the catching up happens while the speaker talks, not in the pause. At
  r = 1 the output is the plan exactly (once caught up).

g₀ is a bound, not a factor, because the plan often slows down in a pause by itself: the
gesture classes decoded from a pause's prosody labels are calm ones. Scaling that motion by
g₀ again froze it (ZEGGS 3-fold CV, 5 training seeds: 21 % of the last fold's frames under
10°/s against the speaker's 6 %); bounded, already slow motion plays as planned (12 %), and
a plan that keeps swinging through a pause, as on speech in other voices, is held to the
speaker's pause speed.

Everything is causal given the gate, and the gate at time t needs the speech only up to
t + MIN_PAUSE_S + RAMP_S (:data:`LOOKAHEAD_S`). Both timings run :class:`RestStage`: the
utterance timing feeds it the whole envelope at once, the live timing chunk by chunk. They
agree exactly where the live motion lag covers the lookahead, except that the live speech
level is estimated from the speech heard so far (the last :data:`LEVEL_WINDOW_S`).
"""

import math

import numpy as np

from gesture_synth.audio.speech_activity import (activity_threshold, log_envelope_levels,
                                                 log_floored, MIN_PAUSE_S, pause_mask)
from gesture_synth.errors import ParameterError
from gesture_synth.motion.trajectory import Trajectory

#: Length of the gate's ramps into and out of a pause [s].
RAMP_S = 0.2
#: Time constant of the pull back to the planned pose after a pause [s].
PULL_S = 0.25
#: Lookahead the gate needs beyond a sample's time [s].
LOOKAHEAD_S = MIN_PAUSE_S + RAMP_S
#: Speech the live speech level is estimated from [s].
LEVEL_WINDOW_S = 30.0


def rest_gate(pause: np.ndarray, times_s: np.ndarray, *, hop_s: float,
              ramp_s: float = RAMP_S, speech_starts: bool = True) -> np.ndarray:
    """Return the gate g(t) at ``times_s`` from a per-frame pause mask.

    g is 0 inside a pause except for its first ``ramp_s`` (a ramp down from 1) and its
    last ``ramp_s`` (a ramp up to 1), and 1 elsewhere. Frame k covers [k·hop, (k+1)·hop).
    ``speech_starts``: frame 0 is the start of the speech, so a pause there has no ramp down
    (there is no stroke before it to follow through).
    """
    pause = np.asarray(pause, dtype=bool)
    t = np.asarray(times_s, dtype=float)
    g = np.ones(len(t))
    order = None if np.all(t[1:] >= t[:-1]) else np.argsort(t, kind='stable')
    ts = t if order is None else t[order]
    edges = np.diff(np.concatenate([[0], pause.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    # each pause touches only its own samples: [lo, hi) of the sorted times
    los = np.searchsorted(ts, starts * hop_s, side='left')
    his = np.searchsorted(ts, ends * hop_s, side='left')
    touched = his > los      # pauses with samples (a live chunk has one at most)
    for a, b, lo, hi in zip(starts[touched], ends[touched], los[touched], his[touched]):
        t0, t1, tt = a * hop_s, b * hop_s, ts[lo:hi]
        down = (np.zeros(hi - lo) if a == 0 and speech_starts
                else np.clip(1.0 - (tt - t0) / ramp_s, 0.0, 1.0))
        up = np.clip(1.0 - (t1 - tt) / ramp_s, 0.0, 1.0)
        idx = slice(lo, hi) if order is None else order[lo:hi]
        g[idx] = np.minimum(g[idx], np.maximum(down, up))
    return g


class RestFilter:
    """The hold filter of the module docstring, fed sample by sample (both timings).

    Parameters
    ----------
    fps : float
        Sample rate of the trajectory [samples/s].
    pause_gain : float
        g₀, the bound on the pause speed relative to the mean speech speed, in [0, 1].
    pull_s : float
        Time constant of the pull back to the planned pose [s].
    pause_energy : float, optional
        ρ, the training speaker's kinetic energy in pauses ÷ in speech
        (:mod:`gesture_synth.model.speaker_timing`). Given, it replaces the speed bound: in
        a pause every step is scaled by ``f = min(1, √(ρ·E_s / E_p))``, where E_s and E_p
        are the plan's mean squared step over the speech and over the pauses so far, so
        that the output keeps ρ of the speech's energy in pauses (the speaker's) where the
        plan has more, and plays as planned where it has less.
    """

    def __init__(self, fps: float, *, pause_gain: float = 0.0, pull_s: float = PULL_S,
                 pause_energy: float = None):
        if not (fps > 0 and pull_s > 0 and 0.0 <= pause_gain <= 1.0):
            raise ParameterError(f'Need fps > 0, pull_s > 0 and pause_gain in [0, 1], got '
                                 f'{fps!r}, {pull_s!r}, {pause_gain!r}.')
        if pause_energy is not None and not (np.isfinite(pause_energy) and pause_energy >= 0):
            raise ParameterError(f'pause_energy must be a ratio >= 0; got {pause_energy!r}.')
        self.pause_gain = float(pause_gain)
        self.pause_energy = None if pause_energy is None else float(pause_energy)
        self.c = 1.0 - np.exp(-1.0 / (pull_s * fps))
        self.prev_plan = None       # last planned sample x_{k-1}
        self.prev_out = None        # last output sample y_{k-1}
        self.speech_sum, self.speech_n = 0.0, 0     # planned speed over the speech so far
        self.speech_sq, self.pause_sq, self.pause_n = 0.0, 0.0, 0   # squared steps so far

    def apply(self, planned: np.ndarray, gate: np.ndarray) -> np.ndarray:
        """Filter the next planned samples [shape=(n, n_channels)] with their gate values r.

        The recursion runs in a numba kernel (:mod:`gesture_synth.synthesis._rest_kernel`),
        bit-identical to it written sample by sample in numpy.
        """
        x = np.ascontiguousarray(planned, dtype=float)
        gate = np.ascontiguousarray(gate, dtype=float)
        out = np.empty_like(x)
        if len(x) == 0:
            return out
        if self.prev_out is None:       # the very first sample is the plan itself
            out[0] = x[0]
            self.prev_plan, self.prev_out = x[0].copy(), x[0].copy()
            x, gate, rest = x[1:], gate[1:], out[1:]
        else:
            rest = out
        if len(x):
            steps = np.empty_like(x)        # np.diff of prev_plan then x, without its wrapper
            np.subtract(x[0], self.prev_plan, out=steps[0])
            np.subtract(x[1:], x[:-1], out=steps[1:])
            speeds = np.sqrt(np.matmul(steps[:, None, :], steps[:, :, None])[:, 0, 0])
            sums = np.array([self.speech_sum, self.speech_sq, self.pause_sq])
            counts = np.array([self.speech_n, self.pause_n], dtype=np.int64)
            from gesture_synth.synthesis._rest_kernel import hold_kernel   # on use
            rest[:] = hold_kernel(x, gate, speeds, np.asarray(self.prev_plan, dtype=float),
                                  np.asarray(self.prev_out, dtype=float), self.c,
                                  self.pause_gain, self.pause_energy or 0.0,
                                  self.pause_energy is not None, sums, counts)
            self.speech_sum, self.speech_sq, self.pause_sq = sums.tolist()
            self.speech_n, self.pause_n = counts.tolist()
            self.prev_plan, self.prev_out = x[-1].copy(), rest[-1].copy()
        return out


class RestStage:
    """Speech activity, pauses, gate and hold filter over a stream of trajectory samples.

    Parameters
    ----------
    fps : float
        Sample rate of the trajectory [samples/s]; sample k is at k / fps.
    envelope_rate : float
        Rate of the rhythm envelope [Hz].
    pause_gain : float
        g₀ of the module docstring.
    pause_energy : float, optional
        ρ of :class:`RestFilter` (replaces g₀ when given).
    """

    def __init__(self, fps: float, envelope_rate: float, *, pause_gain: float = 0.0,
                 keep_s: float = LEVEL_WINDOW_S + 2 * LOOKAHEAD_S, pause_energy: float = None):
        self.fps, self.rate = float(fps), float(envelope_rate)
        self.filter = RestFilter(fps, pause_gain=pause_gain, pause_energy=pause_energy)
        self.keep = None if keep_s is None else int(np.ceil(keep_s * self.rate))
        self.log_envelope = np.zeros(0)         # log_floored of the envelope kept
        self.env_start = 0                      # absolute index of log_envelope[0]
        self.n_env = 0                          # envelope samples pushed in all

    def push_envelope(self, samples: np.ndarray) -> None:
        """Add rhythm-envelope samples; keep the last ``keep_s`` of them (all if None).

        Their log is taken here, once, not again at every :meth:`apply`.
        """
        self.log_envelope = np.concatenate([self.log_envelope, log_floored(samples)])
        self.n_env += len(samples)
        if self.keep is not None and len(self.log_envelope) > self.keep:
            drop = len(self.log_envelope) - self.keep
            self.log_envelope = self.log_envelope[drop:]
            self.env_start += drop

    def apply(self, traj: Trajectory) -> Trajectory:
        """Filter the next samples of the stream (in order, on the k / fps grid)."""
        if len(traj) == 0:
            return traj
        first = int(round(traj.times[0] * self.fps))
        known = math.floor(self.n_env / self.rate * self.fps)     # samples with speech
        last = max(first + len(traj), known)
        base = math.ceil(self.env_start / self.rate * self.fps - 1e-9)
        if first < base:
            raise ParameterError(f'Samples from {traj.times[0]:.2f} s are older than the '
                                 'speech the rest stage keeps; feed them in time order.')
        env = self.log_envelope[int(round(base / self.fps * self.rate)) - self.env_start:]
        gate = self._gate(env, last - base, max(1, min(known, last) - base),
                          traj.times - base / self.fps, speech_starts=base == 0)
        return Trajectory(traj.joint_names, traj.times, self.filter.apply(traj.positions, gate),
                          traj.labels)

    def _gate(self, log_env: np.ndarray, n: int, n_heard: int, times: np.ndarray, *,
              speech_starts: bool) -> np.ndarray:
        """Return the gate at ``times`` [s from the window's start] of an ``n``-sample window.

        The window's levels, the threshold of its first ``n_heard`` (the speech heard so
        far), its pauses and their ramps: :func:`rest_gate` of :func:`pause_mask`, in the
        kernels of :mod:`gesture_synth.synthesis._rest_kernel` (bit-identical).
        """
        hop_s = 1.0 / self.fps
        if log_env.size == 0:
            levels = log_envelope_levels(log_env, self.rate, self.fps, 0, n)
            return rest_gate(pause_mask(levels > activity_threshold(levels[:n_heard]),
                                        hop_s=hop_s), times, hop_s=hop_s,
                             speech_starts=speech_starts)
        from gesture_synth.synthesis._rest_kernel import stream_gate, window_levels
        levels = window_levels(log_env, self.rate, self.fps, n)
        min_frames = math.ceil(MIN_PAUSE_S / hop_s - 1e-9)
        return stream_gate(levels, activity_threshold(levels[:n_heard]),
                           np.ascontiguousarray(times, dtype=float), hop_s, RAMP_S,
                           min_frames, speech_starts)
