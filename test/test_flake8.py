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

"""Linter: flake8 over the whole repository, as `ros2 pkg create` sets up (99 columns).

Uses ament_flake8 (the ROS wheel of scripts/setup_ros.sh) when it is installed, else plain
flake8 with flake8-docstrings and the repository's setup.cfg.
"""

import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
EXCLUDE = ['.venv', 'build', 'install', 'log', '.git', '.pytest_cache']


AMENT_FLAKE8 = """
import sys
from ament_flake8.main import main_with_errors
rc, errors = main_with_errors(argv=sys.argv[1:])
print('\\n'.join(errors))
sys.exit(rc)
"""


def test_flake8():
    # Both run in a fresh interpreter: flake8 forks worker processes, and a fork of this
    # process (which may hold DDS threads from the rclpy tests) can crash in the child.
    try:
        import ament_flake8  # noqa: F401
    except ImportError:
        ament = None
    else:
        ament = subprocess.run([sys.executable, '-c', AMENT_FLAKE8, str(REPO), '--exclude',
                                *EXCLUDE], capture_output=True, text=True, cwd=REPO)
    if ament is not None:
        assert ament.returncode == 0, f'ament_flake8 errors:\n{ament.stdout}{ament.stderr}'
    proc = subprocess.run([sys.executable, '-m', 'flake8', '--config', str(REPO / 'setup.cfg'),
                           str(REPO)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, f'flake8 errors:\n{proc.stdout}{proc.stderr}'
