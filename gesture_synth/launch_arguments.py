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

"""The launch files' arguments as data: names, defaults, choices, descriptions (no launch).

The one home of what ``launch/*.launch.py`` declare, so that an argument two files offer is
written once. ``gesture_chain.launch.py`` declares :data:`CHAIN`; the files that include it
pass its arguments through (:data:`CHAIN_FILE`, which
:mod:`gesture_synth.launch_chain` includes), and ``dynamixel_arms.launch.py`` declares
:data:`ARMS` as well: short names for the chain's servo bus arguments and the views off
(:data:`ARMS_PASS` says which chain argument each one sets). Each launch file turns the data
into ``DeclareLaunchArgument`` actions with :func:`declare`, so this module imports nothing of
launch (not installed where the core is tested) and the launch files use only its public API.
"""

from dataclasses import dataclass, replace
from typing import Callable, Optional, Tuple

#: The values of an on/off argument.
FLAG = ('true', 'false')
#: The speech sources that ``source:=`` accepts.
SOURCES = ('file', 'audio_capture', 'say')


@dataclass(frozen=True)
class ShareFile:
    """A file under the package's share folder (``share/gesture_synth``; the source tree)."""

    parts: Tuple[str, ...]


@dataclass(frozen=True)
class Argument:
    """One launch argument: what ``DeclareLaunchArgument`` is given."""

    name: str
    default: object              # a str, or a ShareFile
    description: str
    choices: Optional[Tuple[str, ...]] = None


#: The chain that every launch file includes.
CHAIN_FILE = ShareFile(('launch', 'gesture_chain.launch.py'))

#: gesture_chain.launch.py's arguments, in the order ``--show-args`` lists them.
CHAIN = (
    Argument('source', 'file', 'Speech: a sound file, a microphone, or the say action.',
             SOURCES),
    Argument('model', '', "Model file ('' = the shipped model)."),
    Argument('config', ShareFile(('config', 'gesture_synth.yaml')),
             'Parameter file of the nodes.'),
    Argument('urdf', ShareFile(('urdf', 'avatar.urdf')),
             'URDF of the avatar (its limits bind the player).'),
    Argument('rest_pose', ShareFile(('config', 'rest_pose.yaml')),
             "The arms' one rest pose (player, say, servo arms)."),
    Argument('wav', ShareFile(('examples', 'hello.wav')),
             'Speech to play (source:=file; WAV or FLAC).'),
    Argument('voice', 'en-us', 'espeak-ng voice of say goals that name none.'),
    Argument('rviz', 'true', 'Show the avatar in RViz.', FLAG),
    Argument('robot_state_publisher', 'true',
             'Publish /tf and /robot_description from joint_states.', FLAG),
    Argument('dynamixel', 'false', 'Drive the Dynamixel servo arms from joint_states.', FLAG),
    Argument('play_audio', 'true', 'Play the speech on the loudspeaker (audio_player).', FLAG),
    Argument('playout_delay', '0.25',
             'Sound and motion come this long after the stamps [s] (play_audio:=true): more '
             "than the audio arrival delay plus the device's output latency."),
    Argument('dynamixel_config', ShareFile(('config', 'dynamixel.yaml')),
             'Parameter file of the servo arms.'),
    Argument('dynamixel_port', '',
             "Serial device of the servo bus, e.g. /dev/ttyUSB0 ('' = dynamixel_config's)."),
    Argument('dynamixel_baud', '', "Baud rate of the servo bus ('' = dynamixel_config's)."),
    Argument('dynamixel_autostart', 'true',
             'Configure and activate the servo arms at start (false: by lifecycle '
             'transitions).', FLAG),
)

#: dynamixel_arms.launch.py's own arguments: {its name: the chain argument it sets}.
ARMS_PASS = {'rviz': 'rviz', 'robot_state_publisher': 'robot_state_publisher',
             'port': 'dynamixel_port', 'baud': 'dynamixel_baud',
             'autostart': 'dynamixel_autostart'}
#: Where dynamixel_arms.launch.py's defaults differ from the chain's: headless.
ARMS_DEFAULTS = {'rviz': 'false', 'robot_state_publisher': 'false'}


def _renamed(arguments, names: dict, defaults: dict) -> tuple:
    """Return the arguments ``names`` picks ({new name: old name}), renamed, with defaults."""
    old = {a.name: a for a in arguments}
    return tuple(replace(old[was], name=new, default=defaults.get(new, old[was].default))
                 for new, was in names.items())


#: dynamixel_arms.launch.py's arguments: the chain's, renamed, with its defaults.
ARMS = _renamed(CHAIN, ARMS_PASS, ARMS_DEFAULTS)


def declare(arguments, declare_argument: Callable, share_file: Callable = None) -> list:
    """Return one launch action per argument, in order.

    Parameters
    ----------
    arguments : iterable of Argument
    declare_argument : callable
        ``launch.actions.DeclareLaunchArgument``.
    share_file : callable, optional
        Turns a :class:`ShareFile`'s parts into the launch file's substitution of that file
        (``PathJoinSubstitution([FindPackageShare('gesture_synth'), *parts])``); needed only
        where a default is a ShareFile (else ValueError).
    """
    actions = []
    for a in arguments:
        default = a.default
        if isinstance(default, ShareFile):
            if share_file is None:
                raise ValueError(f'the default of {a.name!r} is a file under the share folder '
                                 f'({"/".join(default.parts)}): pass share_file')
            default = share_file(default.parts)
        extra = {} if a.choices is None else {'choices': list(a.choices)}
        actions.append(declare_argument(a.name, default_value=default,
                                        description=a.description, **extra))
    return actions
