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
"""A WAV file -> prosody -> decoder -> player -> the Dynamixel servo arms (lifecycle node).

Headless by default (``rviz:=true robot_state_publisher:=true`` to watch the avatar too).
``port:=`` and ``baud:=`` name the servo bus (default: config/dynamixel.yaml's); the arms
configure and activate themselves (``autostart:=false``: by lifecycle transitions).

The graph is launch/gesture_chain.launch.py's; every argument of it passes through
(``ros2 launch gesture_synth dynamixel_arms.launch.py --show-args``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration

from gesture_synth.launch_arguments import ARMS, ARMS_PASS, declare
from gesture_synth.launch_chain import include_chain


def generate_launch_description():
    """Return the graph that drives the servo arms from speech."""
    return LaunchDescription([
        *declare(ARMS, DeclareLaunchArgument),
        include_chain({
            'source': 'file',
            'dynamixel': 'true',
            **{chain_name: LaunchConfiguration(name) for name, chain_name in ARMS_PASS.items()},
        }),
    ])
