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

"""Prosody-driven synthesis of beat gestures (Bozkurt, Yemez and Erzin, 2016).

The core of the package (everything outside ``gesture_synth.nodes``) never imports ROS as it
loads (``launch_chain`` imports launch in the functions that only launch files call): speech
audio goes in, arm joint trajectories come out.
"""

__version__ = '0.1.0'
