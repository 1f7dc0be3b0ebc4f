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

"""The gesture pool (§2.2): every recorded gesture phrase with what unit selection needs.

Each phrase keeps its class, its joint-angle trajectory (first and last pose follow from
it), the speech-rhythm vector of the speech it was made with (§2.3, eq. 8) and that
speech's level (:mod:`gesture_synth.audio.speech_level`; not in the paper). The phrases
are stored end to end in one array with offsets, so that the pool is a handful of plain
arrays in the model file.
"""

from dataclasses import dataclass

import numpy as np

from gesture_synth.motion.trajectory import slew_limit
from gesture_synth.errors import ParameterError


#: Quantile of the speaker's in-phrase steps used as the slew limit (see max_step).
STEP_QUANTILE = 0.99


@dataclass
class GesturePool:
    """Gesture phrases of every class, stored end to end.

    Attributes
    ----------
    channel_names : list of str
        Names of the angle channels [n_channels], e.g. LeftArm_Zrotation.
    fps : float
        Frame rate of frames [frames/s].
    labels : np.ndarray [shape=(n_phrases,), int]
        Gesture class of each phrase.
    offsets : np.ndarray [shape=(n_phrases + 1,), int]
        Phrase i is frames[offsets[i]:offsets[i + 1]].
    frames : np.ndarray [shape=(n_frames, n_channels), rad]
        Joint angles of all phrases, unwrapped within each phrase.
    rhythm : np.ndarray [shape=(n_phrases, n_bands)]
        Speech-rhythm vector of each phrase (eq. 8), rows summing to 1.
    speech_level : np.ndarray [shape=(n_phrases,), dB], optional
        Level of the speech each phrase was made with, relative to its take's speech level
        (:func:`gesture_synth.audio.speech_level.span_levels`); NaN where unknown (a model
        file written before it was kept).
    """

    channel_names: list
    fps: float
    labels: np.ndarray
    offsets: np.ndarray
    frames: np.ndarray
    rhythm: np.ndarray
    speech_level: np.ndarray = None

    def __post_init__(self):
        self.labels = np.asarray(self.labels, dtype=np.int64)
        self.offsets = np.asarray(self.offsets, dtype=np.int64)
        self.frames = np.asarray(self.frames, dtype=float)
        self.rhythm = np.asarray(self.rhythm, dtype=float)
        n = len(self.labels)
        self.speech_level = (np.full(n, np.nan) if self.speech_level is None
                             else np.asarray(self.speech_level, dtype=float).reshape(-1))
        if (len(self.offsets) != n + 1 or self.offsets[0] != 0
                or self.offsets[-1] != len(self.frames) or np.any(np.diff(self.offsets) < 1)):
            raise ParameterError('Gesture pool offsets do not index its frames: '
                                 f'{n} phrases, {len(self.frames)} frames.')
        if self.rhythm.shape[0] != n:
            raise ParameterError(f'Gesture pool has {n} phrases but {len(self.rhythm)} '
                                 'rhythm vectors.')
        if len(self.speech_level) != n:
            raise ParameterError(f'Gesture pool has {n} phrases but {len(self.speech_level)} '
                                 'speech levels.')
        self._steps = {}                 # quantile -> max_step (the live path asks per frame)
        self._range = None

    @classmethod
    def from_phrases(cls, channel_names, fps: float, labels, phrases, rhythm,
                     speech_level=None) -> 'GesturePool':
        """Build a pool from a list of per-phrase angle arrays [shape=(n_i, n_channels)]."""
        phrases = [np.unwrap(np.asarray(p, dtype=float), axis=0) for p in phrases]
        lengths = [len(p) for p in phrases]
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        frames = (np.concatenate(phrases) if phrases
                  else np.zeros((0, len(channel_names))))
        rhythm = np.asarray(rhythm, dtype=float).reshape(len(phrases), -1)
        return cls(list(channel_names), float(fps), np.asarray(labels), offsets, frames, rhythm,
                   speech_level)

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def n_channels(self) -> int:
        """Number of angle channels."""
        return self.frames.shape[1]

    @property
    def durations_s(self) -> np.ndarray:
        """Duration of each phrase [shape=(n_phrases,), s]."""
        return np.diff(self.offsets) / self.fps

    @property
    def first_pose(self) -> np.ndarray:
        """Opening pose ω_b of each phrase (eq. 18) [shape=(n_phrases, n_channels), rad]."""
        return self.opening_poses(slice(None))

    @property
    def last_pose(self) -> np.ndarray:
        """Closing pose ω_e of each phrase (eq. 18) [shape=(n_phrases, n_channels), rad]."""
        return self.closing_poses(slice(None))

    def opening_poses(self, phrases) -> np.ndarray:
        """Return ω_b of the given phrases (indices or a slice) alone, not of the whole pool.

        The live chain's unit selection asks for a class's candidates at each request, and
        :attr:`first_pose` gathers every phrase's first.
        """
        return self.frames[self.offsets[:-1][phrases]]

    def closing_poses(self, phrases) -> np.ndarray:
        """Return ω_e of the given phrases (indices, one index or a slice) alone."""
        return self.frames[self.offsets[1:][phrases] - 1]

    def phrase(self, i: int) -> np.ndarray:
        """Return the joint angles of phrase i [shape=(n_i, n_channels), rad]."""
        return self.frames[self.offsets[i]:self.offsets[i + 1]]

    def members(self, label: int) -> np.ndarray:
        """Return the indices of the phrases of class label."""
        return np.flatnonzero(self.labels == label)

    def max_step(self, quantile: float = STEP_QUANTILE) -> np.ndarray:
        """Per-channel ``quantile`` of the frame-to-frame changes inside the phrases [rad].

        The synthesizer's slew limit. Not the largest step: the largest steps of motion
        capture are mostly tracking glitches and the fastest strokes (the ZEGGS take has 113
        steps over 20° in one frame, up to 72°, i.e. 2,000 °/s), and letting synthesis move
        that fast anywhere put a stretched phrase's glitch or a boundary blend at glitch
        speed.
        """
        if quantile not in self._steps:
            steps = np.abs(np.diff(self.frames, axis=0))
            inside = np.ones(len(steps), dtype=bool)
            inside[self.offsets[1:-1] - 1] = False      # a step across two phrases is not one
            self._steps[quantile] = (np.quantile(steps[inside], quantile, axis=0)
                                     if inside.any() else np.zeros(self.n_channels))
        return self._steps[quantile].copy()

    def bound(self, positions: np.ndarray, prev: np.ndarray = None) -> np.ndarray:
        """Slew-limit (from ``prev`` if given) and clamp samples into the pool's ranges."""
        low, high = self.joint_range()
        return np.clip(slew_limit(positions, self.max_step(), prev), low, high)

    def joint_range(self) -> tuple:
        """Per-channel (low, high) of all pool angles [rad]."""
        if self._range is None:
            self._range = (self.frames.min(axis=0), self.frames.max(axis=0))
        return self._range[0].copy(), self._range[1].copy()

    def to_dict(self) -> dict:
        """Return the pool as plain arrays (for the model file)."""
        return {'channel_names': np.array(self.channel_names), 'fps': np.array(self.fps),
                'labels': self.labels, 'offsets': self.offsets, 'frames': self.frames,
                'rhythm': self.rhythm, 'speech_level': self.speech_level}

    @classmethod
    def from_dict(cls, d: dict) -> 'GesturePool':
        """Rebuild a pool written by :meth:`to_dict` (without speech levels: NaN)."""
        return cls([str(c) for c in d['channel_names']], float(d['fps']), d['labels'],
                   d['offsets'], d['frames'], d['rhythm'], d.get('speech_level'))
