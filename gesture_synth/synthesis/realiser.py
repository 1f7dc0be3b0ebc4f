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

"""What both timings do after decoding: units, their scaling and joins, rest in pauses.

The settings and steps that turn decoded gesture phrases into motion, in one object that
the utterance timing (:class:`~gesture_synth.synthesis.synthesizer.Synthesizer`) owns and
the live timing (:class:`~gesture_synth.synthesis.live.LiveDecoder`) is given: how a phrase
is cut into units (:func:`~gesture_synth.synthesis.unit_selection.split_span`), the weights
of eq. 21, the amplitude, the trajectory builder's bounds, the rest stage with the training
speaker's pause energy, and the speaker's stroke offsets. Both timings realise the same
units from it, and nothing in the live timing calls back into the synthesizer.
"""

import numpy as np

from gesture_synth.synthesis.amplitude import check_amplitude
from gesture_synth.synthesis.animation import TrajectoryBuilder
from gesture_synth.synthesis.beat_alignment import SpeakerOffsets
from gesture_synth.synthesis.pauses import RestStage
from gesture_synth.synthesis.unit_selection import (CausalSelector, check_level_share,
                                                    check_weights, split_span)


class Realiser:
    """The post-decoding steps of a model, shared by both timings.

    Parameters
    ----------
    model : GestureModel
        Its pool, candidate sets' durations, settings (pause gain g₀) and speaker timing.
    candidates : CandidateSets
        Each class's pool phrases (eq. 18–19's candidates).
    alpha, beta : float
        Unit-selection weights of eq. 21 (read at every selection: they may change live).
    level_share : float
        λ of the level match in eq. 21's speech term.
    amplitude : float
        Scale of the motion around the pool's mean pose.
    split_phrases : bool
        Cut a phrase much longer than its class's typical one into several units.
    """

    def __init__(self, model, candidates, *, alpha: float, beta: float, level_share: float,
                 amplitude: float, split_phrases: bool):
        check_weights(alpha, beta)
        self.model, self.candidates = model, candidates
        self.alpha, self.beta = float(alpha), float(beta)
        self.level_share = check_level_share(level_share)
        self.amplitude = check_amplitude(amplitude)
        self.split_phrases = bool(split_phrases)

    @property
    def pool(self):
        """The model's pool of recorded gesture phrases."""
        return self.model.pool

    @property
    def fps(self) -> float:
        """Sample rate of the motion [samples/s]."""
        return self.model.pool.fps

    @property
    def channel_names(self) -> list:
        """Angle channels of the motion."""
        return self.model.channel_names

    def new_builder(self) -> TrajectoryBuilder:
        """Return a trajectory builder bounded by the pool's own steps and joint ranges."""
        pool = self.model.pool
        return TrajectoryBuilder(pool.channel_names, pool.fps, max_step=pool.max_step(),
                                 limits=pool.joint_range())

    def selector(self) -> CausalSelector:
        """Return a causal unit selector with these weights, for eq. 18–21."""
        return CausalSelector(self.model.pool, self.candidates, weights=self)

    def unit_spans(self, state: int, start_s: float, end_s: float) -> list:
        """Return the spans (state, a, b) whose units realise one phrase from start_s to end_s.

        One span, unless ``split_phrases``: then :func:`split_span` at the class's typical
        phrase length. Both timings cut phrases here, so they realise the same units.
        """
        if not self.split_phrases:
            return [(int(state), float(start_s), float(end_s))]
        return split_span(state, start_s, end_s, self.candidates.typical_s(int(state)))

    def scaled(self, frames: np.ndarray) -> np.ndarray:
        """Scale a phrase around the pool's mean pose by the amplitude parameter."""
        if self.amplitude == 1.0:
            return frames
        centre = self.model.pool.frames.mean(axis=0)
        return centre + self.amplitude * (frames - centre)

    def bound(self, positions: np.ndarray, prev: np.ndarray = None) -> np.ndarray:
        """Slew-limit (from ``prev``) and clamp motion into the pool's ranges."""
        return self.model.pool.bound(positions, prev)

    @property
    def stroke_offsets(self) -> SpeakerOffsets:
        """Where the training speaker's strokes fall relative to the peaks (retiming target)."""
        return SpeakerOffsets.from_timing(self.model.timing)

    @property
    def pause_energy(self) -> float:
        """ρ, the training speaker's pause ÷ speech kinetic energy; None in a format-1 model."""
        ratio = float(self.model.timing.get('pause_ke_ratio', np.nan))
        return ratio if np.isfinite(ratio) else None

    def rest_stage(self, envelope_rate: float, **kwargs) -> RestStage:
        """Return a fresh rest stage (:mod:`~gesture_synth.synthesis.pauses`) with ρ (or g₀)."""
        return RestStage(self.fps, envelope_rate,
                         pause_gain=float(self.model.settings.get('pause_gain', 0.0)),
                         pause_energy=self.pause_energy, **kwargs)
