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

"""Linter: every Python file of the repository starts with the Apache-2.0 header.

ament_copyright is not on PyPI; this does its job for the one license the project uses:
the header is the first 13 lines of gesture_synth/__init__.py, verbatim (any year).
"""

import pathlib
import re

REPO = pathlib.Path(__file__).resolve().parents[1]
SKIP = {'.venv', 'build', 'install', 'log', '.git', '.pytest_cache', '__pycache__'}


def _header_pattern() -> re.Pattern:
    lines = (REPO / 'gesture_synth' / '__init__.py').read_text().splitlines()[:13]
    text = '\n'.join(lines)
    assert 'Apache License, Version 2.0' in text
    return re.compile(re.escape(text).replace(r'2026', r'20\d\d(?:\-20\d\d)?'))


def _python_files():
    for path in REPO.rglob('*.py'):
        if not SKIP.intersection(path.relative_to(REPO).parts):
            yield path


def test_copyright_headers():
    pattern = _header_pattern()
    missing = [str(p.relative_to(REPO)) for p in _python_files()
               if not pattern.match(p.read_text(encoding='utf-8'))]
    assert not missing, f'{len(missing)} files lack the Apache-2.0 header: {missing}'
