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
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    """Return the graph that drives the servo arms from speech."""
    chain = PathJoinSubstitution([FindPackageShare('gesture_synth'), 'launch',
                                  'gesture_chain.launch.py'])
    return LaunchDescription([
        DeclareLaunchArgument('rviz', default_value='false', choices=['true', 'false'],
                              description='Show the avatar in RViz.'),
        DeclareLaunchArgument('robot_state_publisher', default_value='false',
                              choices=['true', 'false'],
                              description='Publish /tf and /robot_description.'),
        DeclareLaunchArgument('port', default_value='',
                              description="Serial device of the servo bus, e.g. /dev/ttyUSB0 "
                                          "('' = config/dynamixel.yaml's)."),
        DeclareLaunchArgument('baud', default_value='',
                              description="Baud rate of the servo bus ('' = "
                                          "config/dynamixel.yaml's)."),
        DeclareLaunchArgument('autostart', default_value='true', choices=['true', 'false'],
                              description='Configure and activate the arms at start.'),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(chain), launch_arguments={
            'source': 'file',
            'dynamixel': 'true',
            'rviz': LaunchConfiguration('rviz'),
            'robot_state_publisher': LaunchConfiguration('robot_state_publisher'),
            'dynamixel_port': LaunchConfiguration('port'),
            'dynamixel_baud': LaunchConfiguration('baud'),
            'dynamixel_autostart': LaunchConfiguration('autostart'),
        }.items()),
    ])
