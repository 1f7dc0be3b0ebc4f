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

"""The truth file of a synthetic corpus (``truth.json``): what made it, to score against.

It holds the true gesture process (class names, transition matrix, initial distribution,
duration pmfs: the HSMM's Λ) and every generator setting, the speaker calibration
included, so that a trained model can be compared with the truth and a corpus remade.
"""

import json
import os
import pathlib

import numpy as np

from gesture_synth.corpus.gesture_process import (CLASS_NAMES, CLASS_STYLE, DURATION_MEAN_S,
                                                  DURATION_MIN_S, DURATION_SHAPE,
                                                  duration_pmfs, STARTPROB, TRANSMAT)
from gesture_synth.corpus.synthetic_motion import (DRIFT_DEG, GLIDE_DEG, PEAKS_PER_BEAT,
                                                   POSTURE_JITTER_DEG, POSTURE_SPREAD_DEG,
                                                   POSTURES_DEG, PREPARATION_S,
                                                   RETRACTION_LEAN_S, RETRACTION_S, SHIFT_S,
                                                   STROKE_DIRECTION, STROKE_END_S, STROKE_S,
                                                   STROKE_VARIATION, Targets, WOBBLE_DEG)
from gesture_synth.corpus.synthetic_speech import ONSET_S, TAIL_S, VOICES
from gesture_synth.errors import ParameterError
from gesture_synth.timing import D_MAX_FRAMES, HOP_S, MOTION_FPS, WORKING_SR

#: Version of the truth file (and of the corpus layout).
CORPUS_FORMAT = 1


def load_truth(corpus_dir) -> dict:
    """Read truth.json: class names, transmat, startprob, duration_pmfs (numpy arrays)."""
    path = pathlib.Path(corpus_dir) / 'truth.json'
    try:
        truth = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError) as err:
        raise ParameterError(f'Cannot read {os.fspath(path)!r}: {err}.') from err
    if truth.get('format') != CORPUS_FORMAT:
        raise ParameterError(f'{os.fspath(path)!r} has format {truth.get("format")!r}; this '
                             f'version reads format {CORPUS_FORMAT}.')
    for key in ('transmat', 'startprob', 'duration_pmfs'):
        truth[key] = np.asarray(truth[key], dtype=float)
    truth['class_names'] = tuple(truth['class_names'])
    return truth


def write_truth(path: pathlib.Path, seed: int, minutes: float, n_utt: int, total_s: float,
                targets: Targets, *, n_seeds_per_class: int, utterance_s: tuple) -> None:
    """Write truth.json for a corpus made with these settings (see the module doc)."""
    truth = {
        'format': CORPUS_FORMAT,
        'class_names': list(CLASS_NAMES),
        'transmat': TRANSMAT.tolist(),
        'startprob': STARTPROB.tolist(),
        'hop_s': HOP_S,
        'd_max_frames': D_MAX_FRAMES,
        'duration_pmfs': np.round(duration_pmfs(), 12).tolist(),
        'duration_pmf_index': 'duration_pmfs[i][d-1] = P(phrase of class i lasts d frames)',
        'seed': seed,
        'minutes': minutes,
        'n_utterances': n_utt,
        'duration_s': round(total_s, 6),
        'generator': {
            'duration_mean_s': list(DURATION_MEAN_S), 'duration_shape': list(DURATION_SHAPE),
            'duration_min_s': list(DURATION_MIN_S), 'duration_law': 'discretised gamma',
            'postures_deg': {k: [list(j) for j in v] for k, v in POSTURES_DEG.items()},
            'posture_joints': ['LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm'],
            'posture_axes': 'ZYX', 'class_style': CLASS_STYLE, 'voices': list(VOICES),
            'posture_spread_deg': POSTURE_SPREAD_DEG, 'posture_jitter_deg': POSTURE_JITTER_DEG,
            'stroke_direction_deg': STROKE_DIRECTION.tolist(),
            'stroke_variation': STROKE_VARIATION, 'stroke_s': STROKE_S,
            'stroke_end_s': STROKE_END_S, 'preparation_s': PREPARATION_S,
            'retraction_s': RETRACTION_S, 'shift_s': SHIFT_S,
            'retraction_lean_s': RETRACTION_LEAN_S,
            'onset_s': list(ONSET_S), 'tail_s': list(TAIL_S), 'glide_deg': GLIDE_DEG,
            'wobble_deg': WOBBLE_DEG,
            'drift_deg': DRIFT_DEG, 'peaks_per_beat': PEAKS_PER_BEAT,
            'n_seeds_per_class': n_seeds_per_class, 'utterance_s': list(utterance_s),
            'motion_fps': MOTION_FPS, 'sample_rate': WORKING_SR,
            'calibration': targets._asdict(),
        },
    }
    path.write_text(json.dumps(truth, indent=1) + '\n', encoding='utf-8')
