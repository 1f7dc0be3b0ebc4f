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


"""The model file refuses what it cannot trust: corrupt, truncated, newer, or foreign files."""

import json
import zipfile

import numpy as np
import pytest

from gesture_synth.errors import ModelFileError
from gesture_synth.model.model_file import (FORMAT_VERSION, load_model_file, ModelFile,
                                            save_model_file)


def tiny_model():
    return ModelFile({'note': 'test'}, {'prosody': {'a': np.arange(3)},
                                        'hsmm': {'pi': np.ones(2) / 2},
                                        'pool': {'names': np.array(['x', 'y'])},
                                        'timing': {'pause_ke_ratio': np.array(0.2)}},
                     'HIERARCHY')


def test_round_trip(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    back = load_model_file(path)
    assert back.settings == {'note': 'test'}
    np.testing.assert_array_equal(back.components['prosody']['a'], np.arange(3))
    assert list(back.components['pool']['names']) == ['x', 'y']
    assert back.skeleton_bvh == 'HIERARCHY'
    assert back.version == FORMAT_VERSION


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match='No model file'):
        load_model_file(tmp_path / 'none.npz')


def test_truncated_file(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    with pytest.raises(ModelFileError, match='corrupt, truncated'):
        load_model_file(path)


def test_garbage_file(tmp_path):
    path = tmp_path / 'm.npz'
    path.write_text('this is not a model')
    with pytest.raises(ModelFileError, match='corrupt, truncated'):
        load_model_file(path)


def rewrite_header(path, **changes):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays['header']))
    header.update(changes)
    arrays['header'] = np.array(json.dumps(header))
    np.savez(path, **arrays)


def test_newer_format_is_refused(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    rewrite_header(path, version=FORMAT_VERSION + 1, written_by='gesture_synth 9.0')
    with pytest.raises(ModelFileError, match='Upgrade gesture_synth'):
        load_model_file(path)


def test_old_format_is_refused(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    rewrite_header(path, version=0)
    with pytest.raises(ModelFileError, match='old model format'):
        load_model_file(path)


def without_timing(path):
    """Drop the ``timing`` component of a model file (what format 1 wrote)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if not k.startswith('timing/')}
    np.savez(path, **arrays)


def test_format_1_is_read_without_the_speaker_timing(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    without_timing(path)
    rewrite_header(path, version=1)
    back = load_model_file(path)
    assert back.version == 1 and not back.components['timing']
    np.testing.assert_array_equal(back.components['prosody']['a'], np.arange(3))


def test_format_2_without_the_speaker_timing_is_refused(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    without_timing(path)
    with pytest.raises(ModelFileError, match="no 'timing' component"):
        load_model_file(path)


def test_foreign_npz_is_refused(tmp_path):
    path = tmp_path / 'other.npz'
    np.savez(path, x=np.arange(3))
    with pytest.raises(ModelFileError, match='no header'):
        load_model_file(path)


def test_no_pickle_inside(tmp_path):
    path = save_model_file(tmp_path / 'm.npz', tiny_model())
    with zipfile.ZipFile(path) as zf:
        for name in zf.namelist():
            with zf.open(name) as fh:
                np.lib.format.read_magic(fh)
                header = np.lib.format.read_array_header_1_0(fh)
                assert header[2] != np.dtype(object)


def test_object_arrays_are_refused(tmp_path):
    bad = ModelFile({}, {'prosody': {'x': np.array([{}, 1], dtype=object)}})
    with pytest.raises(ModelFileError, match='plain array'):
        save_model_file(tmp_path / 'm.npz', bad)


def test_header_claiming_a_huge_array_is_refused(tmp_path):
    """A 300-byte file whose .npy header claims 80 GB: refused before numpy allocates it."""
    import io
    head = io.BytesIO()
    np.lib.format.write_array_header_1_0(head, {'descr': '<f8', 'fortran_order': False,
                                                'shape': (10 ** 10,)})
    path = tmp_path / 'claim.npz'
    with zipfile.ZipFile(path, 'w') as zf:
        zf.writestr('header.npy', head.getvalue() + bytes(64))
    assert path.stat().st_size < 400
    with pytest.raises(ModelFileError, match='claims an array of 80000000000 bytes'):
        load_model_file(path)


def test_zip_bomb_is_refused(tmp_path):
    """A small file inflating past MAX_MODEL_BYTES is refused before it is inflated."""
    from gesture_synth.model.model_file import MAX_MODEL_BYTES
    path = tmp_path / 'bomb.npz'
    zeros = bytes(1 << 22)
    with zipfile.ZipFile(path, 'w', compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open('pool/x.npy', 'w', force_zip64=True) as fh:
            for _ in range(MAX_MODEL_BYTES // len(zeros) + 1):
                fh.write(zeros)
    assert path.stat().st_size < MAX_MODEL_BYTES // 100
    with pytest.raises(ModelFileError, match='MAX_MODEL_BYTES'):
        load_model_file(path)


def test_save_refuses_a_missing_folder(tmp_path):
    from gesture_synth.errors import OutputError
    with pytest.raises(OutputError, match='does not exist'):
        save_model_file(tmp_path / 'no' / 'm.npz', tiny_model())


def shipped_with_a_level_stream():
    from gesture_synth.model.gesture_model import GestureModel
    from gesture_synth.model.level_stream import LevelStream
    model = GestureModel.load(None)
    e = np.random.default_rng(3).dirichlet(np.ones(4), model.hsmm.n_states)
    model.level = LevelStream(np.array([-30.0, -30.0, -21.5]), e, 0.3)
    return model


def test_level_stream_round_trip(tmp_path):
    from gesture_synth.model.gesture_model import GestureModel
    model = shipped_with_a_level_stream()
    back = GestureModel.load(model.save(tmp_path / 'm.npz'))
    np.testing.assert_array_equal(back.level.edges, model.level.edges)
    np.testing.assert_array_equal(back.level.E, model.level.E)
    assert back.level.emission_weight == 0.3
    labels = np.random.default_rng(4).integers(0, model.hsmm.n_labels, 300)
    levels = np.random.default_rng(5).uniform(-30.0, 0.0, 300)
    assert (back.decoding_hsmm.decode(back.observations(labels, levels))
            == model.decoding_hsmm.decode(model.observations(labels, levels)))


def test_a_format_1_file_loads_without_a_level_stream_and_decodes_as_before(tmp_path):
    """A format 1 file (no ``timing``, no ``level``) decodes with the prosody stream alone."""
    from gesture_synth.model.gesture_model import GestureModel
    model = GestureModel.load(None)
    assert load_model_file(None).components.get('level')       # the shipped one has it
    model.level = None                                          # a model trained without it
    assert model.decoding_hsmm is model.hsmm
    labels = np.random.default_rng(6).integers(0, model.hsmm.n_labels, 300)
    np.testing.assert_array_equal(model.observations(labels), labels)
    path = model.save(tmp_path / 'm.npz')
    without_timing(path)
    rewrite_header(path, version=1)
    assert load_model_file(path).version == 1
    again = GestureModel.load(path)
    assert again.level is None and not again.timing
    assert again.decoding_hsmm.decode(labels) == model.hsmm.decode(labels)


def test_a_level_stream_of_the_wrong_shape_is_refused(tmp_path):
    from gesture_synth.model.gesture_model import GestureModel
    model = shipped_with_a_level_stream()
    path = model.save(tmp_path / 'm.npz')
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays['level/edges'] = np.array([-9.0])
    np.savez(path, **arrays)
    with pytest.raises(ModelFileError, match='inconsistent'):
        GestureModel.load(path)
