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

"""Streaming prosody for the live timing: raw frames, eq. 4 features and rhythm envelope.

:class:`StreamingProsody` takes audio chunks of any size and returns the frames that the
chunk completes, identical (to rounding) to :func:`prosody.extract_frames` on the whole
concatenated audio: frame k needs samples ``[k·hop, k·hop + window)`` and no padding, and
the same kernels run on the same samples. Only the samples not yet consumed by a frame are
kept (fewer than one window, in a fixed buffer), so memory does not grow with the stream;
the voicing's silence level is taken of the running peak (:mod:`gesture_synth.audio.pitch`), one
number carried from chunk to chunk.
Input must already be mono at ``WORKING_SR``: the prosody node resamples before pushing.

The eq. 4 features need a normalisation that cannot see the future. :class:`RunningNorm`
keeps exponentially-weighted sums ``S0, S1, S2`` (weight, Σx, Σx²) per feature, started
from a *warm-up prior* worth ``prior_weight_s`` seconds of frames with the prior's mean
and variance; every frame first updates the sums (log F0: voiced frames only) and is then
normalised by their mean and standard deviation. With ``halflife_s=None`` the sums never
forget (cumulative statistics). :func:`running_features` is the same computation offline,
so a stream and a file can be compared; deltas lag ``delta_width`` frames (see prosody).
"""

import logging

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.audio.pitch import (FMAX_HZ, FMIN_HZ, SILENCE_THRESHOLD, SPLIT_FRAMES,
                                       THRESHOLD, VOICING_THRESHOLD, helper_pool)
from gesture_synth.audio.prosody import (DELTA_WIDTH, STD_FLOOR, NormStats, ProsodyFrames,
                                         delta_valid, extract_frames, frame_grid)
from gesture_synth.audio.rhythm import RhythmEnvelope
from gesture_synth.kernels import kernel
from gesture_synth.timing import HOP_S, WORKING_SR

logger = logging.getLogger(__name__)

#: Prior for the running normalisation: [intensity (ln of mean square), ln F0, confidence],
#: a broad guess for conversational speech with pauses (speaker-neutral 150 Hz). Give the
#: training corpus' NormStats instead where one is known.
DEFAULT_PRIOR = NormStats(mean=np.array([-10.0, np.log(150.0), 0.5]),
                          std=np.array([5.0, 0.35, 0.4]))
#: Weight of the prior [s of frames].
PRIOR_WEIGHT_S = 2.0
#: Half-life of the running statistics [s]; None = cumulative.
HALFLIFE_S = 30.0


_EMPTY = ProsodyFrames.concatenate([])


class RunningNorm:
    """Causal mean-variance normalisation of [I, log F0, c] with a warm-up prior.

    Parameters
    ----------
    prior : NormStats, optional
        Starting statistics (e.g. the training corpus'); default ``DEFAULT_PRIOR``.
    prior_weight_s : float
        How many seconds of frames the prior counts for [s]; > 0.
    halflife_s : float or None
        Half-life of the exponential forgetting [s]; None keeps everything.
    """

    def __init__(self, *, prior: NormStats | None = None,
                 prior_weight_s: float = PRIOR_WEIGHT_S,
                 halflife_s: float | None = HALFLIFE_S):
        prior = DEFAULT_PRIOR if prior is None else prior
        if not prior_weight_s > 0:
            raise ParameterError(f'prior_weight_s={prior_weight_s} must be > 0 s, e.g. 2.0')
        if halflife_s is not None and not halflife_s > 0:
            raise ParameterError(f'halflife_s={halflife_s} must be > 0 s (e.g. 30) or None')
        self.prior = prior
        self.prior_weight_s = prior_weight_s
        self.halflife_s = halflife_s
        n0 = prior_weight_s / HOP_S
        mean, std = np.asarray(prior.mean, float), np.asarray(prior.std, float)
        self._sums = np.stack([np.full(3, n0), n0 * mean, n0 * (std ** 2 + mean ** 2)])
        self._decay = 1.0 if halflife_s is None else 0.5 ** (HOP_S / halflife_s)
        self._held = np.nan

    def update(self, frames: ProsodyFrames) -> np.ndarray:
        """Normalise the next frames, updating the statistics [shape=(n_frames, 3)]."""
        raw = np.empty((len(frames), 3))          # np.column_stack's, without its wrapper
        raw[:, 0] = frames.intensity
        raw[:, 1] = np.log(np.where(frames.voiced, frames.f0_hz, 1.0))
        raw[:, 2] = frames.confidence
        out = np.empty_like(raw)
        self._held = _running_norm(raw, frames.voiced, self._sums, self._decay,
                                   STD_FLOOR, self._held, out)
        return out


@kernel('f8[:,::1], b1[::1], f8[:,::1], f8, f8, f8, f8[:,::1]')
def _running_norm(raw, voiced, sums, decay, std_floor, held, out):
    """Update sums in place frame by frame and write the normalised rows; return held."""
    for k in range(raw.shape[0]):
        for j in range(3):
            if j == 1 and not voiced[k]:
                continue
            x = raw[k, j]
            sums[0, j] = decay * sums[0, j] + 1.0
            sums[1, j] = decay * sums[1, j] + x
            sums[2, j] = decay * sums[2, j] + x * x
        if voiced[k]:
            held = raw[k, 1]
        for j in range(3):
            mean = sums[1, j] / sums[0, j]
            var = sums[2, j] / sums[0, j] - mean * mean
            std = max(np.sqrt(max(var, 0.0)), std_floor)
            x = held if j == 1 else raw[k, j]
            out[k, j] = 0.0 if np.isnan(x) else (x - mean) / std
    return held


def running_features(frames: ProsodyFrames, *, prior: NormStats | None = None,
                     prior_weight_s: float = PRIOR_WEIGHT_S,
                     halflife_s: float | None = HALFLIFE_S,
                     delta_width: int = DELTA_WIDTH) -> np.ndarray:
    """Eq. 4 with the streaming normalisation, offline [shape=(n_frames, 6)].

    Same as pushing the audio through :class:`StreamingProsody` and collecting
    ``features`` plus ``flush_features``.
    """
    norm = RunningNorm(prior=prior, prior_weight_s=prior_weight_s,
                       halflife_s=halflife_s).update(frames)
    if not len(norm):
        return np.zeros((0, 6))
    pad = np.concatenate([np.repeat(norm[:1], delta_width, axis=0), norm,
                          np.repeat(norm[-1:], delta_width, axis=0)])
    return np.hstack([norm, delta_valid(pad, delta_width)])


class StreamingProsody:
    """Incremental prosody: push chunks of any size, get frames, features and envelope.

    Parameters
    ----------
    sr : int
        Input rate; must be ``WORKING_SR`` (resample before pushing).
    fmin, fmax, threshold, voicing_threshold, silence_threshold
        As :func:`prosody.extract_frames`; the silence threshold is taken of the peak of
        everything pushed so far, which the stream carries across chunks.
    prior, prior_weight_s, halflife_s
        Running normalisation, as :class:`RunningNorm`.
    norm : RunningNorm, optional
        A running normalisation to go on with instead (the previous stream's :attr:`norm`:
        the same voice, remembered; ``prior`` and its weights are then not used).
    delta_width : int
        Regression-delta half-width N: feature rows lag the frames by N frames.
    rhythm : bool
        Also stream the rhythm envelope (:meth:`take_envelope`).

    Attributes
    ----------
    running_peak : float
        Largest |sample| pushed so far, of which the voicing's silence level is taken. It
        never decays, as Praat's peak of a whole recording: a click louder than the speech
        keeps later quiet speech unvoiced until a new stream starts.
    """

    def __init__(self, *, sr: int = WORKING_SR, fmin: float = FMIN_HZ,
                 fmax: float = FMAX_HZ, threshold: float = THRESHOLD,
                 voicing_threshold: float = VOICING_THRESHOLD,
                 silence_threshold: float = SILENCE_THRESHOLD,
                 prior: NormStats | None = None, prior_weight_s: float = PRIOR_WEIGHT_S,
                 halflife_s: float | None = HALFLIFE_S, delta_width: int = DELTA_WIDTH,
                 rhythm: bool = True, norm: RunningNorm | None = None):
        if sr != WORKING_SR:
            raise ParameterError(f'sr={sr} but streaming needs {WORKING_SR} Hz input; '
                                 'resample before pushing (the prosody node does)')
        if not (isinstance(delta_width, (int, np.integer)) and delta_width >= 1):
            raise ParameterError(f'delta_width={delta_width!r} must be an int >= 1, e.g. 2')
        self.sr, self.fmin, self.fmax, self.threshold = sr, fmin, fmax, threshold
        self.voicing_threshold, self.silence_threshold = voicing_threshold, silence_threshold
        self.delta_width = int(delta_width)
        self.frame_length, self.hop_length = frame_grid(sr)
        self._pitch_args = dict(sr=sr, fmin=fmin, fmax=fmax, threshold=threshold,
                                voicing_threshold=voicing_threshold,
                                silence_threshold=silence_threshold)
        extract_frames(np.zeros(self.frame_length), **self._pitch_args)  # validates once
        self._buf = np.zeros(self.frame_length)
        self._fill = 0
        # Largest |sample| pushed so far: a buffered sample lies inside the window of the
        # next frame, whose running peak in the batch includes it anyway.
        self.running_peak = 0.0
        self.n_frames = 0
        self._norm = norm if norm is not None else RunningNorm(
            prior=prior, prior_weight_s=prior_weight_s, halflife_s=halflife_s)
        self._context = np.zeros((0, 3))
        self.n_features = 0
        self._rhythm = RhythmEnvelope(sr=sr) if rhythm else None
        self._envelope: list[np.ndarray] = []

    @property
    def norm(self) -> RunningNorm:
        """The running normalisation (its statistics of the voice so far)."""
        return self._norm

    def push(self, samples: np.ndarray) -> ProsodyFrames:
        """Add samples [shape=(n,)] at ``sr``; return the frames they complete.

        A push of a long block (a file read block by block: ``pitch.SPLIT_FRAMES`` frames or
        more) filters its rhythm envelope on a helper thread while its frames are analysed
        (:func:`~gesture_synth.audio.pitch.helper_pool`), to the same numbers as on one
        thread; a live push of a frame or two stays on the caller's thread.
        """
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        rhythm = None
        if self._rhythm is not None and len(x):
            pool = (helper_pool() if (self._fill + len(x)) // self.hop_length >= SPLIT_FRAMES
                    else None)
            if pool is None:
                self._envelope.append(self._rhythm.push(x))
            else:
                rhythm = pool.submit(self._rhythm.push, x)
        if self._fill + len(x) < self.frame_length:
            self._buf[self._fill:self._fill + len(x)] = x
            self._fill += len(x)
            self.running_peak = max(self.running_peak, float(np.abs(x).max(initial=0.0)))
            return _EMPTY
        work = np.concatenate([self._buf[:self._fill], x])
        try:
            frames = extract_frames(work, running_peak=self.running_peak,
                                    first_frame=self.n_frames, **self._pitch_args)
        finally:
            if rhythm is not None:
                self._envelope.append(rhythm.result())
        self.running_peak = max(self.running_peak, float(np.abs(x).max()))
        rest = work[len(frames) * self.hop_length:]
        self._fill = len(rest)
        self._buf[:self._fill] = rest
        self.n_frames += len(frames)
        return frames

    def features(self, frames: ProsodyFrames) -> np.ndarray:
        """Normalise the frames just pushed; return the eq. 4 rows now complete.

        Rows come out in order, ``delta_width`` frames behind the frames (row index =
        ``n_features`` before the call); [shape=(n_ready, 6)].
        """
        if not len(frames):
            return np.zeros((0, 6))
        norm = self._norm.update(frames)
        n = self.delta_width
        if len(norm) == 1 and len(self._context) == 2 * n:
            return self._next_row(norm)
        if self.n_features == 0 and len(self._context) == 0:
            norm = np.concatenate([np.repeat(norm[:1], n, axis=0), norm])
        context = np.concatenate([self._context, norm])
        rows = self._rows(context)
        self._context = context[-2 * n:] if len(context) >= 2 * n else context
        return rows

    def flush_features(self) -> np.ndarray:
        """At the end of the stream, return the last ``delta_width`` rows (edge held)."""
        n = self.delta_width
        if len(self._context) == 0:
            return np.zeros((0, 6))
        context = np.concatenate([self._context, np.repeat(self._context[-1:], n, axis=0)])
        rows = self._rows(context)
        self._context = np.zeros((0, 3))
        return rows

    def _next_row(self, norm: np.ndarray) -> np.ndarray:
        """Return the row of one new frame after a full context, as :meth:`_rows` gives it.

        The regression delta of :func:`~gesture_synth.audio.prosody.delta_valid` in Python
        floats, in its order of operations (so to the bit): a stream's usual push is one
        25 ms frame, where the arrays' wrappers cost more than the three sums
        (bench_streaming, issue 22).
        """
        n = self.delta_width
        context = np.concatenate([self._context, norm])
        rows = context.tolist()
        scale = 2.0 * sum(lag * lag for lag in range(1, n + 1))
        delta = []
        for j in range(3):
            acc = 0.0
            for lag in range(1, n + 1):
                acc += lag * (rows[n + lag][j] - rows[n - lag][j])
            delta.append(acc / scale)
        self._context = context[-2 * n:]
        self.n_features += 1
        return np.array([rows[n] + delta])

    def _rows(self, context: np.ndarray) -> np.ndarray:
        """Feature rows of the context rows that have N rows on either side."""
        n = self.delta_width
        delta = delta_valid(context, n)
        self.n_features += len(delta)
        return np.hstack([context[n:n + len(delta)], delta])

    def take_envelope(self) -> np.ndarray:
        """Return the rhythm-envelope samples produced since the last call [80 Hz]."""
        out = np.concatenate(self._envelope) if self._envelope else np.zeros(0)
        self._envelope = []
        return out
