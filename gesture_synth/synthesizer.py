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

"""Public path of the two timings (the README imports from here).

:class:`~gesture_synth.synthesis.synthesizer.Synthesizer` (utterance timing) and
:class:`~gesture_synth.synthesis.live.LiveSynthesizer` (live timing).
"""

from gesture_synth.synthesis.live import LiveSynthesizer  # noqa: F401
from gesture_synth.synthesis.synthesizer import Synthesizer  # noqa: F401

__all__ = ['LiveSynthesizer', 'Synthesizer']
