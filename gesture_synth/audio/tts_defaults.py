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

"""The defaults of the text-to-speech front end, in a module that imports nothing.

:mod:`gesture_synth.audio.tts` uses (and re-exports) them; the command line's parser reads
them from here, so that ``gesture-synth -h`` need not import numpy and the audio stack
(issue 22: the parser is built in every call).
"""

#: Default espeak-ng voice.
DEFAULT_VOICE = 'en-us'
#: Longest text accepted in one utterance [characters] (a few minutes of speech).
MAX_TEXT_CHARS = 5000
#: Longest one TTS call may take by default [s]: espeak-ng says MAX_TEXT_CHARS in about
#: 1 s here; a network engine gets far more than its usual few seconds.
TIMEOUT_S = 30.0
