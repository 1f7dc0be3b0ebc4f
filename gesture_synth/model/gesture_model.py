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


"""A trained gesture model: the pieces that synthesis needs, loaded from a model file.

Training (§2–3) produces the prosody clusterer Λ^p, the gesture clusterer Λ^g, the HSMM
Λ^gp = (A, B, D, Π) and the gesture pool; this class holds them with the settings that made
them, and reads and writes them through :mod:`gesture_synth.model.model_file`.
"""

from dataclasses import dataclass, field

import numpy as np

from gesture_synth.audio.speech_level import frame_levels
from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.errors import ModelFileError, ParameterError
from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.level_stream import LevelStream
from gesture_synth.model.model_file import load_model_file, ModelFile, save_model_file
from gesture_synth.model.pool import GesturePool


@dataclass
class GestureModel:
    """Everything synthesis needs.

    Attributes
    ----------
    prosody_hmm : ParallelBranchHMM
        Λ^p: turns prosody features (eq. 4) into frame-level prosody labels (eq. 5).
    hsmm : HSMM
        Λ^gp: gesture classes with durations, observed through prosody labels (eq. 9–16).
    pool : GesturePool
        The recorded gesture phrases with their rhythm vectors (§2.2, §2.3).
    class_names : list of str
        Name of each gesture class (HSMM state).
    settings : dict
        Training settings and metadata (joint names, channel orders, α, β, ...).
    gesture_hmm : ParallelBranchHMM, optional
        Λ^g, the gesture clusterer (kept for re-segmenting new recordings).
    skeleton_bvh : str
        BVH text of the training skeleton, to write synthesized motion on.
    prior : dict
        Mean and standard deviation of the raw prosody features over the training speech
        (``mean``, ``std``): the warm-up of live normalisation.
    timing : dict
        The training speaker's stroke offsets and pause ÷ speech kinetic energy
        (:func:`gesture_synth.model.speaker_timing.speaker_timing`); empty in a model file of
        format 1, whose rules then run as they did.
    level : LevelStream, optional
        The HSMM's second emission stream, the speech level (:mod:`gesture_synth.model.
        level_stream`); None (a model trained without it, or any format 1 file): the
        prosody labels alone, as the paper.
    """

    prosody_hmm: ParallelBranchHMM
    hsmm: HSMM
    pool: GesturePool
    class_names: list
    settings: dict = field(default_factory=dict)
    gesture_hmm: ParallelBranchHMM = None
    skeleton_bvh: str = ''
    prior: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    level: LevelStream = None

    @property
    def decoding_hsmm(self) -> HSMM:
        """The HSMM both decoders run: Λ^gp, or Λ^gp over (prosody label, level bin)."""
        if self.level is None:
            return self.hsmm
        key = (id(self.hsmm), id(self.level))
        if getattr(self, '_joint_key', None) != key:
            self._joint, self._joint_key = self.level.joint(self.hsmm), key
        return self._joint

    def observations(self, prosody_labels: np.ndarray, levels=None) -> np.ndarray:
        """Return what :attr:`decoding_hsmm` observes: the labels, or the joint labels.

        ``levels`` are the frames' :class:`~gesture_synth.audio.speech_level.FrameLevels`
        [dB]; only a model with a level stream needs them.
        """
        if self.level is None:
            return np.asarray(prosody_labels)
        return self.level.labels(prosody_labels, levels)

    def observations_of(self, prosody_labels: np.ndarray, envelope: tuple) -> np.ndarray:
        """:meth:`observations` of a take's labels, its levels from its rhythm envelope.

        ``envelope`` is (samples, rate) from the take's start; the levels are
        :func:`~gesture_synth.audio.speech_level.frame_levels`, as training measures them.
        """
        if self.level is None:
            return np.asarray(prosody_labels)
        return self.observations(prosody_labels,
                                 frame_levels(envelope[0], envelope[1], len(prosody_labels)))

    def clusterer_classes(self, segments: list) -> list:
        """Map decoded (class, start, n) phrases onto the gesture clusterer's classes.

        A model with energy sub-classes (:mod:`~gesture_synth.model.energy_classes`) decodes
        halves of the clusterer's classes; the evaluation compares them with the real
        motion's phrases, which the clusterer labels. Other models: the phrases as given.
        """
        parent = self.settings.get('class_parent')
        if not parent:
            return list(segments)
        return [(int(parent[int(c)]), a, n) for c, a, n in segments]

    @property
    def channel_names(self) -> list:
        """Angle channels of the synthesized motion."""
        return list(self.pool.channel_names)

    def save(self, path):
        """Write the model to ``path`` (see :mod:`gesture_synth.model.model_file`)."""
        components = {'prosody': self.prosody_hmm.to_dict(), 'hsmm': self.hsmm.to_dict(),
                      'pool': self.pool.to_dict(),
                      'prior': {k: np.asarray(v) for k, v in self.prior.items()},
                      'timing': {k: np.asarray(v) for k, v in self.timing.items()}}
        if self.gesture_hmm is not None:
            components['gesture'] = self.gesture_hmm.to_dict()
        if self.level is not None:
            components['level'] = self.level.to_dict()
        settings = dict(self.settings, class_names=list(self.class_names))
        return save_model_file(path, ModelFile(settings, components, self.skeleton_bvh))

    @classmethod
    def load(cls, path=None) -> 'GestureModel':
        """Read a model file; ``None`` loads the model shipped with the package."""
        raw = load_model_file(path)
        comp = raw.components
        try:
            model = cls(prosody_hmm=ParallelBranchHMM.from_dict(comp['prosody']),
                        hsmm=HSMM.from_dict(comp['hsmm']),
                        pool=GesturePool.from_dict(comp['pool']),
                        class_names=list(raw.settings.get('class_names', [])),
                        settings=raw.settings,
                        gesture_hmm=(ParallelBranchHMM.from_dict(comp['gesture'])
                                     if comp.get('gesture') else None),
                        skeleton_bvh=raw.skeleton_bvh,
                        prior=dict(comp.get('prior', {})),
                        timing=dict(comp.get('timing', {})),
                        level=(LevelStream.from_dict(comp['level'])
                               if comp.get('level') else None))
        except (KeyError, ValueError, TypeError, IndexError, ParameterError) as exc:
            raise ModelFileError(f'The model file {path or "(shipped)"} is incomplete or '
                                 f'inconsistent ({exc!r}). Retrain it with '
                                 '`gesture-synth train`.') from exc
        if model.hsmm.n_labels != model.prosody_hmm.n_branches:
            raise ModelFileError('The model file is inconsistent: the HSMM observes '
                                 f'{model.hsmm.n_labels} prosody labels but the prosody '
                                 f'clusterer has {model.prosody_hmm.n_branches} branches.')
        return model
