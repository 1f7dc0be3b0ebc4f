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

"""A WAV file -> prosody -> decoder -> player -> the Dynamixel servo arms (lifecycle node)."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node


def generate_launch_description():
    """Return the graph that drives the servo arms from speech (configure/activate by hand)."""
    share = get_package_share_directory('gesture_synth')
    config = LaunchConfiguration('config')
    dxl_config = LaunchConfiguration('dynamixel_config')
    urdf = LaunchConfiguration('urdf')
    model = LaunchConfiguration('model')
    wav = LaunchConfiguration('wav')
    return LaunchDescription([
        DeclareLaunchArgument('model', default_value='',
                              description="Model file ('' = the shipped model)."),
        DeclareLaunchArgument('config', default_value=os.path.join(
            share, 'config', 'gesture_synth.yaml'), description='Parameter file of the nodes.'),
        DeclareLaunchArgument('dynamixel_config', default_value=os.path.join(
            share, 'config', 'dynamixel.yaml'), description='Parameter file of the servo arms.'),
        DeclareLaunchArgument('urdf', default_value=os.path.join(share, 'urdf', 'avatar.urdf'),
                              description='URDF whose limits the player enforces.'),
        DeclareLaunchArgument('wav', default_value=os.path.join(share, 'examples', 'hello.wav'),
                              description='Speech to play (WAV or FLAC).'),
        Node(package='gesture_synth', executable='audio_source', name='audio_source',
             parameters=[config, {'file': wav}]),
        Node(package='gesture_synth', executable='prosody_node', name='prosody_node',
             parameters=[config, {'model': model}]),
        Node(package='gesture_synth', executable='decoder_node', name='decoder_node',
             parameters=[config, {'model': model, 'urdf': urdf}]),
        Node(package='gesture_synth', executable='player_node', name='player_node',
             parameters=[config, {'urdf': urdf}]),
        LifecycleNode(package='gesture_synth', executable='dynamixel_arms',
                      name='dynamixel_arms', namespace='', parameters=[dxl_config]),
    ])
