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

"""Linter: the package manifests and URDFs are well-formed XML; package.xml files parse.

xmllint (Debian libxml2-utils) checks well-formedness (the package.xml schema lives on a
server this machine cannot reach); catkin_pkg validates the manifests the way colcon will
(a missing catkin_pkg skips here and fails in CI). Without xmllint, lxml (or the standard
library) does the XML part.
"""

import pathlib
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest

from conftest import require

REPO = pathlib.Path(__file__).resolve().parents[1]
SKIP = {'.venv', 'build', 'install', 'log', '.git'}


def _xml_files():
    for pattern in ('package.xml', '*.urdf', '*.xml', '*.xacro'):
        for path in REPO.rglob(pattern):
            if not SKIP.intersection(path.relative_to(REPO).parts):
                yield path


XML = sorted(set(_xml_files()))


@pytest.mark.parametrize('path', XML, ids=[str(p.relative_to(REPO)) for p in XML])
def test_xml_is_well_formed(path):
    exe = shutil.which('xmllint')
    if exe:
        proc = subprocess.run([exe, '--noout', '--nonet', str(path)], capture_output=True,
                              text=True)
        assert proc.returncode == 0, proc.stderr
    else:
        ET.parse(path)


@pytest.mark.parametrize('path', [p for p in XML if p.name == 'package.xml'],
                         ids=lambda p: str(p.relative_to(REPO)))
def test_package_manifest_is_valid(path):
    catkin_pkg = require('catkin_pkg.package', 'pip install -e ".[dev]"')
    pkg = catkin_pkg.parse_package(str(path))
    pkg.validate()
    assert pkg.name == path.parent.name or path.parent == REPO
