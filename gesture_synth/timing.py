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

"""The time grids that every stage shares, and conversions between them.

The prosody frame (δ = 25 ms hop over 50 ms windows, §2.1) is also the HSMM's time step
(§3, eq. 11); motion capture lives on its own 30 fps grid (§2.2). Frame k of the prosody
grid covers samples [k·hop, k·hop + window) of the audio at the working rate, so a frame
exists only once its whole window has arrived (batch and streaming agree).
"""

import numpy as np

#: Sample rate that every audio input is resampled to before analysis [Hz].
WORKING_SR = 16000
#: Prosody analysis window (§2.1) [s].
FRAME_LENGTH_S = 0.050
#: Prosody frame shift, δ of eq. 11, also the HSMM time step [s].
HOP_S = 0.025
#: Motion frame rate that gesture features are computed on (§2.2) [frames/s].
MOTION_FPS = 30.0
#: Longest gesture phrase the HSMM models, D_max of eq. 11 [s].
D_MAX_S = 10.0
#: Rate of the rhythm envelope (eq. 8's input) [Hz]; here, not in audio.rhythm, so that the
#: nodes that only check the wire layout do not load the filters (scipy.signal).
ENVELOPE_RATE = 80

FRAME_LENGTH = int(round(FRAME_LENGTH_S * WORKING_SR))
HOP_LENGTH = int(round(HOP_S * WORKING_SR))
D_MAX_FRAMES = int(round(D_MAX_S / HOP_S))


def n_prosody_frames(n_samples: int, *, frame_length: int = FRAME_LENGTH,
                     hop_length: int = HOP_LENGTH) -> int:
    """Return how many whole analysis windows fit in n_samples samples."""
    if n_samples < frame_length:
        return 0
    return 1 + (n_samples - frame_length) // hop_length


def frame_centres_s(frames, *, sr: int = WORKING_SR, frame_length: int = FRAME_LENGTH,
                    hop_length: int = HOP_LENGTH) -> np.ndarray:
    """Return the centre time of prosody frames ``frames`` (indices) [s].

    Frame k analyses the ``frame_length`` samples from k·hop on, so what it measures
    happened at k·hop + half a window (25 ms), not at k·hop or half a hop after it.
    """
    return (np.asarray(frames) * hop_length + frame_length / 2.0) / sr


def prosody_frame_times(n_frames: int, *, sr: int = WORKING_SR,
                        frame_length: int = FRAME_LENGTH,
                        hop_length: int = HOP_LENGTH) -> np.ndarray:
    """Return the centre time of each prosody frame [shape=(n_frames,), s]."""
    return frame_centres_s(np.arange(n_frames), sr=sr, frame_length=frame_length,
                           hop_length=hop_length)


def seconds_to_frames(t_s, *, hop_s: float = HOP_S):
    """Convert seconds to the nearest prosody-frame index (works on scalars and arrays)."""
    out = np.rint(np.asarray(t_s, dtype=float) / hop_s).astype(int)
    return int(out) if out.ndim == 0 else out


#: Shortest time between two warnings of a kind [s]: the nodes' ``warn_period_s`` default,
#: and the player's throttle on late trajectories (:mod:`gesture_synth.synthesis.arrival`).
WARN_PERIOD_S = 2.0


def frames_to_seconds(frames, *, hop_s: float = HOP_S):
    """Convert prosody-frame indices (or counts) to seconds from the stream start."""
    out = np.asarray(frames, dtype=float) * hop_s
    return float(out) if out.ndim == 0 else out
