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
"""The speech -> gesture graph that every launch file of the package includes, with arguments.

``source`` picks the speech: ``file`` (audio_source plays ``wav``), ``audio_capture``
(ros-drivers/audio_common's microphone node) or ``say`` (speech_gestures: the say action,
text or TTS audio). The first two feed prosody_node -> decoder_node; all three feed
player_node, which publishes ``joint_states``. ``robot_state_publisher:=false`` and
``rviz:=false`` leave those out (a headless robot, a machine without RViz);
``dynamixel:=true`` adds the servo arms (a lifecycle node that configures and activates itself
unless ``dynamixel_autostart:=false``; ``dynamixel_port:=`` and ``dynamixel_baud:=`` override
those of ``dynamixel_config``).

``play_audio:=true`` (the default) adds audio_player, the loudspeaker: it plays the speech
``playout_delay`` seconds after its stamps, and player_node plays the motion as much later,
so that the arms move with the sound as it is heard. The live chain's motion follows its
speech by ``lag_s`` too: there audio_player adds the ``lag_s`` of its parameter file (the
decoder's); the say action's motion has no lag. ``play_audio:=false`` plays no sound and
does not delay the motion.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch.substitutions import PythonExpression
from launch_ros.actions import LifecycleNode, Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from gesture_synth.launch_arguments import CHAIN, declare


def _source_is(source, *names):
    """Return a condition that holds when the source argument is one of names."""
    return IfCondition(PythonExpression(["'", source, "' in ", repr(list(names))]))


def _dynamixel_arms(context):
    """Return the servo arms' node; port and baud override dynamixel_config's only if given.

    (A launch argument cannot leave a parameter unset: an empty default passed on would
    replace the file's port with ''.)
    """
    given = context.launch_configurations
    overrides = {'autostart': given['dynamixel_autostart'] == 'true', 'urdf': given['urdf'],
                 'rest_pose': given['rest_pose']}
    if given['dynamixel_port']:
        overrides['port'] = given['dynamixel_port']
    if given['dynamixel_baud']:
        if not given['dynamixel_baud'].isdigit():
            raise ValueError(f"the servo bus baud rate {given['dynamixel_baud']!r} "
                             '(baud:=, dynamixel_baud:=) is not a whole number of bit/s; '
                             'e.g. baud:=1000000')
        overrides['baud'] = int(given['dynamixel_baud'])
    return [LifecycleNode(package='gesture_synth', executable='dynamixel_arms',
                          name='dynamixel_arms', namespace='',
                          parameters=[LaunchConfiguration('dynamixel_config'), overrides],
                          condition=IfCondition(LaunchConfiguration('dynamixel')))]


def _playing(play_audio, source, *names):
    """Return a condition: audio is played and the source is one of names."""
    return IfCondition(PythonExpression(["'", play_audio, "' == 'true' and '", source,
                                         "' in ", repr(list(names))]))


def generate_launch_description():
    """Return the gesture chain; its arguments select the speech source and the outputs."""
    share = FindPackageShare('gesture_synth')
    config = LaunchConfiguration('config')
    urdf = LaunchConfiguration('urdf')
    model = LaunchConfiguration('model')
    source = LaunchConfiguration('source')
    rest_pose = LaunchConfiguration('rest_pose')
    # audio_common's capture node publishes AudioDataStamped on `audio_stamped`
    audio_topic = PythonExpression(["'audio_stamped' if '", source,
                                    "' == 'audio_capture' else 'audio'"])
    play_audio = LaunchConfiguration('play_audio')
    delay = PythonExpression(['float(', LaunchConfiguration('playout_delay'), ')'])
    motion_delay = PythonExpression(['float(', LaunchConfiguration('playout_delay'),
                                     ") if '", play_audio, "' == 'true' else 0.0"])
    return LaunchDescription([
        *declare(CHAIN, DeclareLaunchArgument,
                 lambda parts: PathJoinSubstitution([share, *parts])),
        Node(package='gesture_synth', executable='audio_source', name='audio_source',
             parameters=[config, {'file': LaunchConfiguration('wav')}],
             condition=_source_is(source, 'file')),
        # ros-drivers/audio_common: raw S16LE mono 16 kHz; AudioData on `audio`,
        # AudioDataStamped on `audio_stamped`, AudioInfo on `audio_info` (every 5 s)
        Node(package='audio_capture', executable='audio_capture_node', name='audio_capture',
             parameters=[{'format': 'wave', 'channels': 1, 'depth': 16,
                          'sample_rate': 16000, 'sample_format': 'S16LE'}],
             condition=_source_is(source, 'audio_capture')),
        Node(package='gesture_synth', executable='prosody_node', name='prosody_node',
             parameters=[config, {'model': model}], remappings=[('audio', audio_topic)],
             condition=_source_is(source, 'file', 'audio_capture')),
        Node(package='gesture_synth', executable='decoder_node', name='decoder_node',
             parameters=[config, {'model': model, 'urdf': urdf}],
             condition=_source_is(source, 'file', 'audio_capture')),
        Node(package='gesture_synth', executable='speech_gestures', name='speech_gestures',
             parameters=[config, {'model': model, 'urdf': urdf, 'rest_pose': rest_pose,
                                  'voice': LaunchConfiguration('voice')}],
             condition=_source_is(source, 'say')),
        Node(package='gesture_synth', executable='player_node', name='player_node',
             parameters=[config, {'urdf': urdf, 'rest_pose': rest_pose,
                                  'delay_s': motion_delay}]),
        # the loudspeaker: the say action's motion has no lag, the live chain's has lag_s
        Node(package='gesture_synth', executable='audio_player', name='audio_player',
             parameters=[config, {'playout_delay_s': delay, 'lag_s': 0.0}],
             condition=_playing(play_audio, source, 'say')),
        Node(package='gesture_synth', executable='audio_player', name='audio_player',
             parameters=[config, {'playout_delay_s': delay}],
             remappings=[('audio', audio_topic)],
             condition=_playing(play_audio, source, 'file', 'audio_capture')),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             name='robot_state_publisher',
             parameters=[{'robot_description': ParameterValue(Command(['cat ', urdf]),
                                                              value_type=str)}],
             condition=IfCondition(LaunchConfiguration('robot_state_publisher'))),
        Node(package='rviz2', executable='rviz2', name='rviz2',
             arguments=['-d', PathJoinSubstitution([share, 'urdf', 'avatar.rviz'])],
             condition=IfCondition(LaunchConfiguration('rviz'))),
        OpaqueFunction(function=_dynamixel_arms),
    ])
