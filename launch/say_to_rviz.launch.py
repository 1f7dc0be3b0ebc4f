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

"""The say action (text or TTS audio) -> speech_gestures -> player -> robot_state_publisher + RViz.

speech_gestures publishes the speech on ``audio`` (any audio_common player node plays it) and
the planned motion on ``gesture_trajectory`` with the same start stamp; player_node turns it
into ``joint_states``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """Return the graph that says texts sent to the say action with the avatar in RViz."""
    share = get_package_share_directory('gesture_synth')
    config = LaunchConfiguration('config')
    urdf = LaunchConfiguration('urdf')
    model = LaunchConfiguration('model')
    voice = LaunchConfiguration('voice')
    return LaunchDescription([
        DeclareLaunchArgument('model', default_value='',
                              description="Model file ('' = the shipped model)."),
        DeclareLaunchArgument('config', default_value=os.path.join(
            share, 'config', 'gesture_synth.yaml'), description='Parameter file of the nodes.'),
        DeclareLaunchArgument('urdf', default_value=os.path.join(share, 'urdf', 'avatar.urdf'),
                              description='URDF of the avatar.'),
        DeclareLaunchArgument('voice', default_value='en-us',
                              description='espeak-ng voice of goals that name none.'),
        Node(package='gesture_synth', executable='speech_gestures', name='speech_gestures',
             parameters=[config, {'model': model, 'urdf': urdf, 'voice': voice}]),
        Node(package='gesture_synth', executable='player_node', name='player_node',
             parameters=[config, {'urdf': urdf}]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             name='robot_state_publisher',
             parameters=[{'robot_description': ParameterValue(Command(['cat ', urdf]),
                                                              value_type=str)}]),
        Node(package='rviz2', executable='rviz2', name='rviz2',
             arguments=['-d', os.path.join(share, 'urdf', 'avatar.rviz')]),
    ])
