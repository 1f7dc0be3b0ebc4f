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


"""The model file: everything training learned, as plain arrays in one versioned ``.npz``.

A model file is data, not code: it is read with ``allow_pickle=False``, its header is JSON,
and every component (prosody clusterer, gesture clusterer, HSMM, gesture pool) is stored as
the plain arrays of its ``to_dict``. A newer format is refused with a message saying which
version wrote it; a truncated or corrupt file is refused as such.
"""

from dataclasses import dataclass, field
import json
import math
import pathlib
import zipfile

import numpy as np

from gesture_synth import __version__
from gesture_synth.errors import ModelFileError
from gesture_synth.atomic import atomic_outputs
from gesture_synth.resources import data_path

FORMAT_NAME = 'gesture_synth.model'
#: Version written by this code; files of a higher version are refused. Version 2 adds
#: the component ``timing`` (the training speaker's stroke offsets and pause energy,
#: :mod:`gesture_synth.model.speaker_timing`) and the optional ``level`` (the HSMM's level
#: stream, :mod:`gesture_synth.model.level_stream`).
FORMAT_VERSION = 2
#: Oldest version this code can still read. A version-1 file has no ``timing``: its rules
#: run as they did when it was written (strokes on the peaks, the pause speed bound g₀); and
#: no ``level``: it decodes with the prosody stream alone.
MIN_FORMAT_VERSION = 1
#: The first version whose files must hold each component.
REQUIRED_SINCE = {'prosody': 1, 'hsmm': 1, 'pool': 1, 'timing': 2}
#: Where the shipped default model lives inside the package.
SHIPPED_MODEL = data_path('default_model.npz')

#: Largest total uncompressed size of a model file's arrays [bytes]. The shipped model
#: holds about 2 MB; a model trained on hours of motion capture stays far below this.
MAX_MODEL_BYTES = 256 * 2**20

_COMPONENTS = ('prosody', 'gesture', 'hsmm', 'pool', 'prior', 'timing', 'level')


@dataclass
class ModelFile:
    """The raw content of a model file: header plus one dict of arrays per component.

    Attributes
    ----------
    settings : dict
        JSON-serialisable training settings and metadata (class names, joint names, ...).
    components : dict of str to dict
        ``{'prosody': {...}, 'gesture': {...}, 'hsmm': {...}, 'pool': {...},
        'prior': {...}, 'timing': {...}, 'level': {...}}``, each a ``to_dict()`` of plain
        arrays (``level`` only in a model trained with the level stream).
    skeleton_bvh : str
        A BVH text (hierarchy and one reference frame) to write synthesized motion on.
    version : int
        Format version the file was written with.
    """

    settings: dict
    components: dict
    skeleton_bvh: str = ''
    version: int = FORMAT_VERSION
    extra: dict = field(default_factory=dict)


def save_model_file(path, model: ModelFile) -> pathlib.Path:
    """Write ``model`` to ``path`` (compressed ``.npz``), complete or not at all; return it.

    ``path`` must be a regular file or not exist, in an existing folder (OutputError).
    """
    path = pathlib.Path(path)
    header = {'format': FORMAT_NAME, 'version': FORMAT_VERSION,
              'written_by': f'gesture_synth {__version__}', 'settings': model.settings}
    arrays = {'header': np.array(json.dumps(header)), 'skeleton_bvh': np.array(model.skeleton_bvh)}
    for comp, values in model.components.items():
        if comp not in _COMPONENTS:
            raise ModelFileError(f'Unknown model component {comp!r}; expected {_COMPONENTS}.')
        for key, value in values.items():
            arr = np.asarray(value)
            if arr.dtype == object:
                raise ModelFileError(f'{comp}/{key} is not a plain array (dtype object); '
                                     'model files hold numbers and strings only.')
            arrays[f'{comp}/{key}'] = arr
    with atomic_outputs(path) as (tmp,), open(tmp, 'wb') as fh:
        np.savez_compressed(fh, **arrays)
    return path


def load_model_file(path=None) -> ModelFile:
    """Read a model file (the shipped one if ``path`` is None), refusing anything unsound."""
    path = SHIPPED_MODEL if path is None else pathlib.Path(path)
    if not path.is_file():
        hint = (' The shipped model is missing: reinstall the package or run '
                'scripts/train_default_model.sh.' if path == SHIPPED_MODEL else
                ' Train one with `gesture-synth train`, or leave -m out to use the shipped '
                'model.')
        raise ModelFileError(f'No model file at {path}.{hint}')
    try:
        check_sizes(path)
        with open(path, 'rb') as fh, np.load(fh, allow_pickle=False) as data:
            contents = {key: data[key] for key in data.files}
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        raise ModelFileError(f'{path} is not a readable gesture_synth model: it is corrupt, '
                             f'truncated or of another kind ({exc}). Retrain it with '
                             '`gesture-synth train`.') from exc
    header = _read_header(path, contents)
    components = {c: {} for c in _COMPONENTS}
    for key, value in contents.items():
        if '/' in key:
            comp, name = key.split('/', 1)
            components.setdefault(comp, {})[name] = value
    for needed, since in REQUIRED_SINCE.items():
        if header['version'] >= since and not components.get(needed):
            raise ModelFileError(f'{path} has no {needed!r} component: the file is incomplete. '
                                 'Retrain it with `gesture-synth train`.')
    skeleton = str(contents['skeleton_bvh']) if 'skeleton_bvh' in contents else ''
    return ModelFile(header.get('settings', {}), components, skeleton, header['version'])


def check_sizes(path) -> int:
    """Return the uncompressed size of a model file's arrays, checked before any is read.

    The sizes a file claims are checked, not trusted: the zip directory's total must stay
    within ``MAX_MODEL_BYTES`` (a zip bomb is refused before it is inflated), and each
    array's ``.npy`` header (shape x item size) must fit in its zip member (numpy allocates
    the whole array from the header before reading: a 300-byte file claiming 80 GB would
    otherwise end in MemoryError).
    """
    with zipfile.ZipFile(path) as zf:
        members = zf.infolist()
        total = sum(m.file_size for m in members)
        if total > MAX_MODEL_BYTES:
            raise ModelFileError(
                f'{path} claims {total / 2**20:.0f} MiB of arrays, over the '
                f'{MAX_MODEL_BYTES / 2**20:.0f} MiB a model may hold (MAX_MODEL_BYTES): it is '
                'not a gesture_synth model (a zip bomb?); retrain it with `gesture-synth train`.')
        for member in members:
            with zf.open(member) as fh:
                claimed = _array_bytes(fh)
            if claimed > member.file_size:
                raise ModelFileError(
                    f'{path}: {member.filename} claims an array of {claimed} bytes in '
                    f'{member.file_size} bytes: the file is corrupt; retrain it with '
                    '`gesture-synth train`.')
    return total


def _array_bytes(fh) -> int:
    """Return the size the ``.npy`` header at fh claims for its array [bytes]."""
    version = np.lib.format.read_magic(fh)
    read = {(1, 0): np.lib.format.read_array_header_1_0,
            (2, 0): np.lib.format.read_array_header_2_0}.get(version)
    if read is None:
        raise ValueError(f'unsupported .npy format version {version}')
    shape, _, dtype = read(fh)
    return math.prod(int(n) for n in shape) * dtype.itemsize


def _read_header(path: pathlib.Path, contents: dict) -> dict:
    """Parse and check the JSON header: format name and version."""
    if 'header' not in contents:
        raise ModelFileError(f'{path} is an .npz file but not a gesture_synth model '
                             '(it has no header).')
    try:
        header = json.loads(str(contents['header']))
    except json.JSONDecodeError as exc:
        raise ModelFileError(f'The header of {path} is corrupt ({exc}).') from exc
    if header.get('format') != FORMAT_NAME:
        raise ModelFileError(f'{path} is not a gesture_synth model (format '
                             f'{header.get("format")!r}).')
    version = header.get('version')
    if not isinstance(version, int):
        raise ModelFileError(f'{path} has no valid format version ({version!r}).')
    if version > FORMAT_VERSION:
        raise ModelFileError(f'{path} was written in model format {version} by '
                             f'{header.get("written_by", "a newer gesture_synth")}; this '
                             f'gesture_synth {__version__} reads formats up to {FORMAT_VERSION}. '
                             'Upgrade gesture_synth.')
    if version < MIN_FORMAT_VERSION:
        raise ModelFileError(f'{path} is in the old model format {version}, which this version '
                             'no longer reads. Retrain it with `gesture-synth train`.')
    return header
