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


"""The live timing of DESIGN.md: gestures while the speech is still arriving.

Audio chunks of any size go through the streaming prosody extractor (running
normalisation), a fixed-lag Viterbi over the prosody clusterer (one label per frame), the
incremental HSMM decoder (eq. 17 over a sliding window) and causal unit selection. Each
committed gesture phrase is realised at once and its samples are returned; nothing already
returned is ever revised. Every stage keeps a bounded window, so memory and per-frame cost
do not grow with the length of the stream.

The lag budget ``lag_s`` bounds the delay from a speech sample to the phrase that contains
it being committed: the analysis window and the delta lookahead, the prosody labeller's
lag, and the decoder's lag. A player that also plays the speech delays it by ``lag_s``.
"""

from collections import deque

import numpy as np

from .clustering_online import OnlineLabeller
from .hsmm import IncrementalDecoder
from .prosody import NormStats
from .prosody_stream import running_features, StreamingProsody
from .rhythm import rhythm_vectors
from .timing import D_MAX_FRAMES, FRAME_LENGTH_S, HOP_S, WORKING_SR
from .trajectory import join_trajectories, Trajectory
from .unit_selection import CausalSelector, PhraseRequest

#: Share of the lag budget given to the prosody labeller (the rest goes to the decoder).
LABELLER_SHARE = 0.25
#: How many labels and phrases the live objects remember for inspection (bounded memory).
HISTORY = 100_000
#: Frames of look-ahead of the regression delta of eq. 4.
DELTA_FRAMES = 2


def split_lag(lag_s: float) -> tuple:
    """Split a lag budget [s] into (labeller, decoder) lags in 25 ms frames."""
    total = int(np.floor((lag_s - FRAME_LENGTH_S) / HOP_S)) - DELTA_FRAMES
    total = max(total, 1)
    labeller = max(1, int(round(LABELLER_SHARE * total)))
    return labeller, max(0, total - labeller)


def model_prior(model) -> NormStats:
    """Return the training speech's raw prosody statistics (live normalisation warm-up)."""
    if model.prior and 'mean' in model.prior:
        return NormStats(mean=np.asarray(model.prior['mean'], dtype=float),
                         std=np.asarray(model.prior['std'], dtype=float))
    return None


class RhythmBuffer:
    """The most recent stretch of the rhythm envelope, indexed by absolute time."""

    def __init__(self, rate: float, keep_s: float):
        self.rate = float(rate)
        self.keep = int(np.ceil(keep_s * rate))
        self.data = np.zeros(0)
        self.start = 0                    # absolute index of data[0]

    def append(self, samples: np.ndarray) -> None:
        """Add new envelope samples, dropping what is older than the window."""
        self.data = np.concatenate([self.data, samples])
        drop = len(self.data) - self.keep
        if drop > 0:
            self.data = self.data[drop:]
            self.start += drop

    def vectors(self, starts_s, ends_s) -> np.ndarray:
        """Eq. 8 rhythm vectors of spans given in absolute seconds."""
        offset = self.start / self.rate
        return rhythm_vectors(self.data, self.rate, np.asarray(starts_s) - offset,
                              np.asarray(ends_s) - offset)


class LiveProsody:
    """First half of the live chain: speech chunks in, prosody labels and rhythm out.

    This is what the prosody node runs: streaming features (eq. 1–4, running
    normalisation) and the fixed-lag Viterbi labeller over Λ^p (eq. 5).
    """

    def __init__(self, model, label_lag: int):
        self.stream = StreamingProsody(prior=model_prior(model))
        self.labeller = OnlineLabeller(model.prosody_hmm, label_lag)
        self.n_samples = 0

    def push(self, samples: np.ndarray) -> tuple:
        """Feed speech at the working rate; return (new labels, new rhythm envelope samples).

        Labels come in frame order without gaps, the first one being frame
        ``labels_emitted`` before the call.
        """
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        self.n_samples += len(x)
        frames = self.stream.push(x)
        envelope = self.stream.take_envelope()
        labels = [lab for row in self.stream.features(frames)
                  for _, lab in self.labeller.push(row)]
        return labels, envelope

    def flush(self) -> list:
        """End the stream: return the labels that were still held back."""
        labels = [lab for row in self.stream.flush_features()
                  for _, lab in self.labeller.push(row)]
        return labels + [lab for _, lab in self.labeller.flush()]


class LiveDecoder:
    """Second half of the live chain: prosody labels in, trajectory samples out.

    This is what the decoder node runs: the incremental HSMM decoder (eq. 17 over a
    sliding window), causal unit selection (eq. 18–21) and smoothing. ``push`` takes the
    labels of consecutive frames and the rhythm envelope that goes with them.
    """

    def __init__(self, synth, decode_lag: int, *, keep_s: float):
        self.synth = synth
        self.decoder = IncrementalDecoder(synth.model.hsmm, decode_lag)
        self.selector = CausalSelector(synth.model.pool, synth.candidates, alpha=synth.alpha,
                                       beta=synth.beta)
        self.builder = synth.new_builder()
        self.rhythm = RhythmBuffer(80.0, D_MAX_FRAMES * HOP_S + keep_s + 2.0)
        self.segments = deque(maxlen=HISTORY)      # recent committed gesture phrases

    @property
    def channel_names(self) -> list:
        """Angle channels of the returned samples."""
        return self.synth.model.channel_names

    def push(self, labels, envelope=()) -> Trajectory:
        """Take the next frames' prosody labels (and rhythm); return newly committed samples."""
        self.rhythm.append(np.asarray(envelope, dtype=float))
        phrases = []
        for lab in labels:
            phrases += self.decoder.push(int(lab))
        return self.realise(phrases)

    def flush(self, end_s: float = None) -> Trajectory:
        """End the stream: commit the rest; the last phrase reaches ``end_s`` if given."""
        return self.realise(self.decoder.flush(), end_s=end_s)

    def realise(self, phrases: list, *, end_s: float = None) -> Trajectory:
        """Choose, warp and append the units of newly committed phrases."""
        if not phrases:
            return join_trajectories([], self.channel_names)
        self.segments.extend(tuple(int(v) for v in p) for p in phrases)
        starts = np.array([s * HOP_S for _, s, _ in phrases])
        ends = np.array([(s + n) * HOP_S for _, s, n in phrases])
        if end_s is not None:
            ends[-1] = max(ends[-1], end_s)
        vectors = self.rhythm.vectors(starts, ends)
        pool, parts = self.synth.model.pool, []
        for (state, _, _), a, b, vec in zip(phrases, starts, ends, vectors):
            req = PhraseRequest(int(state), float(a), float(b - a), vec)
            unit = self.selector.select(req)
            parts.append(self.builder.append(self.synth.scaled(pool.phrase(unit)), req.start_s,
                                             req.duration_s, req.label))
        return join_trajectories(parts, self.channel_names)


class LiveSynthesizer:
    """Streaming synthesis with a bounded lag: ``push`` audio, get new trajectory samples.

    Parameters
    ----------
    synth : Synthesizer
        Model, weights and bounds to use.
    lag_s : float
        Lag budget [s] (see the module docstring).
    """

    def __init__(self, synth, lag_s: float = None):
        self.synth = synth
        self.lag_s = synth.lag_s if lag_s is None else float(lag_s)
        self.label_lag, self.decode_lag = split_lag(self.lag_s)
        self.prosody = LiveProsody(synth.model, self.label_lag)
        self.decoder = LiveDecoder(synth, self.decode_lag, keep_s=self.lag_s)
        self.labels = deque(maxlen=HISTORY)        # recent prosody labels (for inspection)

    @property
    def channel_names(self) -> list:
        """Angle channels of the returned samples."""
        return self.synth.model.channel_names

    @property
    def segments(self) -> list:
        """Gesture phrases committed so far."""
        return self.decoder.segments

    def push(self, samples: np.ndarray) -> Trajectory:
        """Feed speech at the working rate [shape=(n,)]; return the newly committed samples."""
        labels, envelope = self.prosody.push(samples)
        self.labels.extend(labels)
        return self.decoder.push(labels, envelope)

    def flush(self) -> Trajectory:
        """End the stream: commit and realise everything that is left."""
        labels = self.prosody.flush()
        self.labels.extend(labels)
        head = self.decoder.push(labels)
        tail = self.decoder.flush(end_s=self.prosody.n_samples / WORKING_SR)
        return join_trajectories([head, tail], self.channel_names)


def offline_twin(synth, audio: np.ndarray) -> tuple:
    """Compute offline what the live chain computes with an unbounded lag (for checking).

    Returns the prosody labels and the trajectory of exact decoding on the running-normalised
    features with causal unit selection.
    """
    from .prosody import extract_frames
    from .synthesizer import to_working_rate
    y = to_working_rate(audio, WORKING_SR)
    frames = extract_frames(y, sr=WORKING_SR)
    x = running_features(frames, prior=model_prior(synth.model))
    labels = np.asarray(synth.model.prosody_hmm.predict(x))
    segments, _ = synth.model.hsmm.decode(labels)
    requests = synth.phrase_requests(segments, y, len(y) / WORKING_SR)
    selector = CausalSelector(synth.model.pool, synth.candidates, alpha=synth.alpha,
                              beta=synth.beta)
    builder = synth.new_builder()
    parts = [builder.append(synth.scaled(synth.model.pool.phrase(selector.select(r))),
                            r.start_s, r.duration_s, r.label) for r in requests]
    return labels, segments, join_trajectories(parts, synth.model.channel_names)
