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

"""A model of the real ZEGGS speaker, trained with the CLI's defaults, follows speech.

Scored with :mod:`gesture_synth.evaluation.follow` (written apart from the synthesis code):
decoding the training speech gives the speaker's own phrases, and on speech the model never
heard (espeak-ng voices in four languages, with pauses between the sentences) the arms rest
in the pauses and the motion energy follows the speech, above the time-reversed-audio
control. Files go to tmp only (the take's license).
"""

import numpy as np
import pytest
import soundfile
from scipy.stats import ks_2samp

from gesture_synth.evaluation.follow import evaluate_follow
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_S
from gesture_synth.model.training import Recording, train, TrainingSettings

from conftest import speech_with_pauses


@pytest.fixture(scope='module')
def zeggs_model(zeggs):
    """Train on the whole take with the CLI's defaults (no seeds: unsupervised)."""
    return train([Recording(zeggs['wav'], zeggs['bvh'])], TrainingSettings(mode='unsupervised'),
                 progress=False)


def test_decoding_the_training_speech_gives_the_speakers_phrases(zeggs, zeggs_model):
    model, report = zeggs_model
    y, sr = soundfile.read(str(zeggs['wav']))
    segments = Synthesizer(model).decode(y, sr).segments
    decoded = np.array([n for _, _, n in segments]) * HOP_S
    trained = report.gesture_durations_s
    print(f'{len(trained)} training phrases (median {np.median(trained):.2f} s), '
          f'{len(decoded)} decoded (median {np.median(decoded):.2f} s), '
          f'M_g = {len(model.class_names)}, w = {model.hsmm.emission_weight:.3f}')
    assert 0.8 <= len(decoded) / len(trained) <= 1.25
    assert 0.6 <= np.median(decoded) / np.median(trained) <= 1.6
    assert ks_2samp(decoded, trained).pvalue > 0.05      # same duration distribution


# KE in pauses ÷ speech with the energy sub-classes (issue 20): de 0.33, en-us 0.32, es 0.18,
# fr 0.27 (es was 0.47 before them, an expected failure then); r 0.30 / 0.31 / 0.54 / 0.39
@pytest.mark.parametrize('voice', ['de', 'en-us', 'es', 'fr'])
def test_unseen_speech_rests_in_pauses_and_follows_the_speech(zeggs_model, voice, tmp_path):
    model, _ = zeggs_model
    synth = Synthesizer(model)
    y, sr = speech_with_pauses(tmp_path, voice)
    matched = evaluate_follow(y, sr, synth.plan(y, sr).trajectory.positions, synth.fps)
    reversed_ = evaluate_follow(y, sr, synth.plan(y[::-1].copy(), sr).trajectory.positions,
                                synth.fps)
    print(voice, {k: round(matched[k], 3) for k in ('intensity_logke_r', 'pause_ke_ratio')},
          'reversed r', round(reversed_['intensity_logke_r'], 3))
    assert matched['pause_ke_ratio'] <= 0.35
    assert matched['intensity_logke_r'] >= 0.25
    assert matched['intensity_logke_r'] >= reversed_['intensity_logke_r'] + 0.1
