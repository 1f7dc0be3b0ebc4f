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

"""Linter: docstring conventions (numpydoc flavour of PEP 257) over the whole repository.

Uses ament_pep257 when it is installed (`--convention numpy`, which the project's numpydoc
docstrings follow; ament's own convention wants the summary on the second line), else
pydocstyle. Tests may leave functions undocumented (their names say what they check).
D401 (imperative mood) is left to test_flake8: ament_pep257 applies it to properties too,
which numpydoc documents as attributes ("Number of frames.").
"""

import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
PACKAGE_DIRS = ['gesture_synth', 'launch', 'benchmarks', 'examples', 'setup.py']
IGNORE = ['D105', 'D107', 'D401']
TEST_IGNORE = IGNORE + ['D100', 'D101', 'D102', 'D103', 'D104']


def _run(paths, ignore):
    paths = [str(REPO / p) for p in paths if (REPO / p).exists()]
    try:
        from ament_pep257.main import main
    except ImportError:
        proc = subprocess.run([sys.executable, '-m', 'pydocstyle', '--convention', 'numpy',
                               '--add-ignore', ','.join(ignore), '--match', r'.*\.py',
                               *paths], capture_output=True, text=True)
        return proc.returncode, proc.stdout + proc.stderr
    return main(argv=['--convention', 'numpy', '--add-ignore', *ignore, '--', *paths]), ''


def test_pep257_package():
    rc, out = _run(PACKAGE_DIRS, IGNORE)
    assert rc == 0, f'docstring errors (see the output above):\n{out}'


def test_pep257_tests():
    rc, out = _run(['test'], TEST_IGNORE)
    assert rc == 0, f'docstring errors (see the output above):\n{out}'
