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
"""audio_common's capture node (a microphone) -> prosody -> decoder -> player -> RViz.

The graph is launch/gesture_chain.launch.py's; every argument of it passes through
(``ros2 launch gesture_synth audio_capture_to_rviz.launch.py --show-args``).
"""

from gesture_synth.launch_chain import chain_with_source


def generate_launch_description():
    """Return the graph that listens to a microphone and shows the avatar in RViz."""
    return chain_with_source('audio_capture')
