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

"""`colcon build` of this package with the ROS wheels: the ament_python install layout."""

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import require, unavailable

REPO = pathlib.Path(__file__).resolve().parents[1]
EXECUTABLES = ['audio_source', 'prosody_node', 'decoder_node', 'player_node',
               'gesture_pipeline', 'dynamixel_arms', 'speech_gestures', 'audio_player']


@pytest.mark.ros
@pytest.mark.slow
def test_colcon_build_installs_the_package(tmp_path):
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable))
    if colcon is None:
        unavailable('colcon is not installed: run scripts/setup_ros.sh')
    require('ament_package', 'run scripts/setup_ros.sh')
    venv = str(pathlib.Path(sys.executable).parents[1])
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        p for p in [venv, env.get('AMENT_PREFIX_PATH', '')] if p)
    env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + env.get('PATH', '')
    proc = subprocess.run(
        [colcon, '--log-base', str(tmp_path / 'log'), 'build', '--paths', str(REPO),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install'),
         '--event-handlers', 'console_direct-'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    prefix = tmp_path / 'install' / 'gesture_synth'
    share = prefix / 'share' / 'gesture_synth'
    assert (share / 'package.xml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'gesture_synth').is_file()
    for folder, pattern in (('launch', '*.launch.py'), ('config', '*.yaml'),
                            ('urdf', '*.urdf')):
        expected = {p.name for p in (REPO / folder).glob(pattern)}
        assert expected, folder
        assert expected <= {p.name for p in (share / folder).glob(pattern)}, folder
    assert (share / 'urdf' / 'avatar.rviz').is_file()
    for exe in EXECUTABLES:
        path = prefix / 'lib' / 'gesture_synth' / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
    # every subpackage is installed (the nodes' shared plumbing is one: nodes/bridge/)
    site = next(prefix.glob('lib/python*/site-packages/gesture_synth'))
    for package in sorted((REPO / 'gesture_synth').rglob('__init__.py')):
        rel = package.relative_to(REPO / 'gesture_synth')
        assert (site / rel).is_file(), rel.parent
