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


"""The synthesis's amplitude: the gain on every phrase around the pool's mean pose.

One range and one check for the Synthesizer's ``amplitude`` and the nodes' ``amplitude``
parameter (which sets it live). The robot's own gain, ``Retargeter.amplitude`` around the
URDF neutral pose (:data:`gesture_synth.robot.retarget.MAX_AMPLITUDE`), is another fact.
"""

import numpy as np

from gesture_synth.errors import ParameterError

#: Largest amplitude: 1 plays phrases as recorded, 0 holds the mean pose, 2 doubles them.
MAX_AMPLITUDE = 2.0


def check_amplitude(amplitude: float) -> float:
    """Return amplitude as a float, or raise ParameterError unless it is in [0, MAX]."""
    if not (np.isfinite(amplitude) and 0.0 <= amplitude <= MAX_AMPLITUDE):
        raise ParameterError(f'amplitude = {amplitude!r} must lie in [0, {MAX_AMPLITUDE:g}], '
                             'e.g. 1.0.')
    return float(amplitude)
