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

"""The utterance queue's timing defaults, in a module that imports nothing.

:class:`gesture_synth.synthesis.utterances.UtteranceQueue` checks against them; the command
line's parser and speech_gestures' parameters take their defaults from here, so that
``gesture-synth -h`` need not import numpy (issue 22). The blend is the player's:
:mod:`gesture_synth.robot.blend_defaults`.
"""

#: Rest between two queued utterances [s] by default (``gesture-synth say --gap``,
#: speech_gestures' ``gap_s``), and the gaps accepted.
GAP_S = 0.3
GAP_RANGE_S = (0.0, 60.0)
#: How far after "now" an utterance that can start at once is scheduled [s] by default
#: (speech_gestures' ``lead_s``), and the leads accepted.
LEAD_S = 0.2
LEAD_RANGE_S = (0.0, 10.0)
#: How much of the speaker's recent speech each utterance is planned after [s] by default
#: (``gesture-synth say --context``, speech_gestures' ``context_s``; 0: each utterance on its
#: own, as the paper), and the lengths accepted: as long as the live timing remembers a
#: voice (the half-life of its running normalisation, ``audio.streaming.HALFLIFE_S``).
CONTEXT_S = 30.0
CONTEXT_RANGE_S = (0.0, 600.0)
