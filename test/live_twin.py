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

"""The live chain's offline twin: what it computes with an unbounded lag, made offline.

A reference for the live timing's tests and ``bench_streaming``: the exact HSMM decoding
(eq. 17 over the whole utterance, :meth:`HSMM.decode`, not the incremental decoder) of the
labels of the whole-sequence Viterbi over the running-normalised features, then causal unit
selection and the utterance timing's stroke retiming and rest stage. It lives beside the
tests, not in the package: it is assembled from offline pieces to check the streamed ones.
"""

import numpy as np

from gesture_synth.audio.io import to_working_rate
from gesture_synth.audio.prosody import extract_frames
from gesture_synth.audio.rhythm import rhythm_envelope
from gesture_synth.audio.streaming import running_features
from gesture_synth.motion.trajectory import join_trajectories, Trajectory
from gesture_synth.synthesis.beat_alignment import align_strokes
from gesture_synth.synthesis.live import model_prior
from gesture_synth.synthesis.unit_selection import CausalSelector
from gesture_synth.timing import WORKING_SR


def offline_twin(synth, audio: np.ndarray) -> tuple:
    """Compute offline what the live chain computes with an unbounded lag (for checking).

    Returns the prosody labels and the trajectory of exact decoding on the running-normalised
    features with causal unit selection, strokes retimed as the utterance timing does
    (:func:`~gesture_synth.synthesis.beat_alignment.align_strokes`, if ``align_beats``).
    """
    y = to_working_rate(audio, WORKING_SR)
    frames = extract_frames(y, sr=WORKING_SR)
    x = running_features(frames, prior=model_prior(synth.model))
    labels = np.asarray(synth.model.prosody_hmm.predict(x))
    envelope = rhythm_envelope(y, sr=WORKING_SR)
    segments, _ = synth.model.decoding_hsmm.decode(synth.model.observations_of(labels, envelope))
    requests = synth.phrase_requests(segments, envelope, len(y) / WORKING_SR)
    selector = CausalSelector(synth.model.pool, synth.candidates, weights=synth)
    builder = synth.new_builder()
    parts = [builder.append(synth.scaled(synth.model.pool.phrase(selector.select(r))),
                            r.start_s, r.duration_s, r.label) for r in requests]
    traj = join_trajectories(parts, synth.model.channel_names)
    if synth.align_beats and len(traj) > 1:
        traj = Trajectory(traj.joint_names, traj.times,
                          align_strokes(traj.positions, synth.fps, frames.intensity,
                                        offsets=synth.stroke_offsets), traj.labels)
    if synth.rest_in_pauses:
        traj = synth.rest_in_pauses_of(traj, envelope)
    elif len(traj):
        traj = Trajectory(traj.joint_names, traj.times, synth.model.pool.bound(traj.positions),
                          traj.labels)
    return labels, segments, traj
