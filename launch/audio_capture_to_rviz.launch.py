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

"""audio_common's capture node (a microphone) -> prosody -> decoder -> player -> RViz."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """Return the graph that listens to a microphone and shows the avatar in RViz."""
    share = get_package_share_directory('gesture_synth')
    config = LaunchConfiguration('config')
    urdf = LaunchConfiguration('urdf')
    model = LaunchConfiguration('model')
    return LaunchDescription([
        DeclareLaunchArgument('model', default_value='',
                              description="Model file ('' = the shipped model)."),
        DeclareLaunchArgument('config', default_value=os.path.join(
            share, 'config', 'gesture_synth.yaml'), description='Parameter file of the nodes.'),
        DeclareLaunchArgument('urdf', default_value=os.path.join(share, 'urdf', 'avatar.urdf'),
                              description='URDF of the avatar.'),
        # ros-drivers/audio_common: raw S16LE mono 16 kHz; it publishes AudioData on `audio`,
        # AudioDataStamped on `audio_stamped` and AudioInfo on `audio_info` (every 5 s)
        Node(package='audio_capture', executable='audio_capture_node', name='audio_capture',
             parameters=[{'format': 'wave', 'channels': 1, 'depth': 16,
                          'sample_rate': 16000, 'sample_format': 'S16LE'}]),
        Node(package='gesture_synth', executable='prosody_node', name='prosody_node',
             parameters=[config, {'model': model}],
             remappings=[('audio', 'audio_stamped')]),
        Node(package='gesture_synth', executable='decoder_node', name='decoder_node',
             parameters=[config, {'model': model, 'urdf': urdf}]),
        Node(package='gesture_synth', executable='player_node', name='player_node',
             parameters=[config, {'urdf': urdf}]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             name='robot_state_publisher',
             parameters=[{'robot_description': ParameterValue(Command(['cat ', urdf]),
                                                              value_type=str)}]),
        Node(package='rviz2', executable='rviz2', name='rviz2',
             arguments=['-d', os.path.join(share, 'urdf', 'avatar.rviz')]),
    ])
