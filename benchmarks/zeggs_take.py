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


"""The real ZEGGS take that the quality benchmarks cross-validate on, and its folds.

Read at run time only (its license forbids committing it or anything derived from it);
``GESTURE_SYNTH_ZEGGS`` names another folder holding it.
"""

import os
import pathlib

from gesture_synth.model.training import Recording

REPO = pathlib.Path(__file__).resolve().parents[1]
ZEGGS = pathlib.Path(os.environ.get('GESTURE_SYNTH_ZEGGS',
                                    REPO.parent / 'shared' / 'data' / 'zeggs'))
TAKE = Recording(ZEGGS / '067_Speech_2_x_1_0.wav', ZEGGS / '067_Speech_2_x_1_0_30fps.bvh')
#: Contiguous cross-validation folds of the take.
K = 3
