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

"""The blend between rest and a trajectory, in a module that imports nothing.

:mod:`gesture_synth.robot.playback` (the player) and
:mod:`gesture_synth.synthesis.utterances` (the utterance queue) blend with them; the command
line's parser and the nodes' parameters take their defaults from here, so that
``gesture-synth -h`` need not import numpy (issue 22: the parser is built in every call).
"""

#: Time to blend between rest and a trajectory [s] by default: rise from rest before its
#: start, return to rest after its end (the player's, the utterance queue's, ``gesture-synth
#: say --blend``'s and the nodes' ``blend_s``).
BLEND_S = 0.4
#: Blend times accepted [s] (0: jump).
BLEND_RANGE_S = (0.0, 10.0)
#: A blend (a join onto a trajectory, a rise from or a return to rest) moves each joint at
#: most this share of its velocity limit.
BLEND_SPEED_SHARE = 0.8
