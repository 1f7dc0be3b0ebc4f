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

"""Where the files that ship with the package are: model data, URDF, YAML configs.

Two kinds, one home each:

- package data (``gesture_synth/data/``: the shipped model, speaker statistics) installs with
  the Python package, so it is found next to this module (:func:`data_path`);
- share files (``urdf/``, ``config/``, ``launch/``) install into ``share/gesture_synth`` —
  of the venv (pip), or of a colcon prefix listed in ``AMENT_PREFIX_PATH`` — or sit in the
  source tree of an editable install (:func:`share_path`). Reading ``AMENT_PREFIX_PATH`` is
  what ``ament_index_python`` does; doing it here keeps the core free of ROS imports.
"""

import os
import pathlib
import sys

from gesture_synth.errors import ParameterError

PACKAGE = 'gesture_synth'
#: The installed (or source) Python package folder.
PACKAGE_DIR = pathlib.Path(__file__).resolve().parent
#: The source tree when running from a checkout (holds urdf/, config/, launch/).
SOURCE_ROOT = PACKAGE_DIR.parent


def data_path(name: str) -> pathlib.Path:
    """Return the path of a package data file (e.g. ``'default_model.npz'``)."""
    return PACKAGE_DIR / 'data' / name


def share_roots() -> list:
    """Folders searched for share files, in order: source tree, colcon prefixes, the venv."""
    roots = [SOURCE_ROOT]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            roots.append(pathlib.Path(prefix) / 'share' / PACKAGE)
    roots.append(pathlib.Path(sys.prefix) / 'share' / PACKAGE)
    return roots


def share_path(relative: str) -> pathlib.Path:
    """Return a share file (``'urdf/avatar.urdf'``, ``'config/retarget.yaml'``).

    The source tree comes first, so an editable checkout uses the files being edited.
    """
    for root in share_roots():
        if (root / relative).is_file():
            return root / relative
    searched = ', '.join(str(r) for r in share_roots())
    raise ParameterError(f'{relative!r} is not in any of {searched}; pass its path '
                         'explicitly.')
