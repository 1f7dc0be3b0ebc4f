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

"""The gesture chain as the launch files include it, with their arguments.

Every file under ``launch/`` but ``gesture_chain.launch.py`` is that one graph with a speech
source (and, for the servo arms, a few arguments renamed); this module writes the include
once, so that a wrapper is its docstring and a ``generate_launch_description`` that names its
source.

``launch`` and ``launch_ros`` are imported inside the functions: only a launch file, which
``ros2 launch`` runs where they are installed, calls them, and importing this module (the
tests, the core's tools) needs neither.
"""

from gesture_synth.launch_arguments import CHAIN_FILE


def include_chain(launch_arguments: dict):
    """Return the action that includes the installed gesture chain with these arguments.

    ``launch_arguments`` maps chain argument names to texts or substitutions; the chain's
    other arguments keep the values given on the command line, else their defaults.
    """
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    from launch.substitutions import PathJoinSubstitution
    from launch_ros.substitutions import FindPackageShare

    chain = PathJoinSubstitution([FindPackageShare('gesture_synth'), *CHAIN_FILE.parts])
    return IncludeLaunchDescription(PythonLaunchDescriptionSource(chain),
                                    launch_arguments=launch_arguments.items())


def chain_with_source(source: str):
    """Return the launch description that is the gesture chain with ``source:=source``."""
    from launch import LaunchDescription

    return LaunchDescription([include_chain({'source': source})])
