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


"""Outputs complete or absent: real command-line runs against bad and good output paths."""

import os
import pathlib
import stat
import subprocess
import sys

import numpy as np
import pytest

from gesture_synth.errors import OutputError
from gesture_synth.atomic import atomic_outputs, check_target

REPO = pathlib.Path(__file__).resolve().parents[1]
HELLO = REPO / 'examples' / 'hello.wav'
CLI = pathlib.Path(sys.executable).with_name('gesture-synth')


def run(*args, cwd) -> subprocess.CompletedProcess:
    """Run ``gesture-synth ARGS`` in cwd; return the finished process (text output)."""
    return subprocess.run([str(CLI), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def one_line_error(proc, *words) -> str:
    """Assert a non-zero exit with a one-line error naming every word; return the line."""
    assert proc.returncode != 0, proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'error:' in lines[0], proc.stderr
    for word in words:
        assert str(word) in lines[0], lines[0]
    return lines[0]


def leftovers(folder) -> list:
    """Return the hidden temporaries left in a folder (none after any run)."""
    return sorted(p.name for p in pathlib.Path(folder).iterdir() if p.name.startswith('.'))


@pytest.fixture
def device_node(tmp_path):
    """Return a character device to write to: a private null device if root, else /dev/null."""
    if os.geteuid() == 0:
        node = tmp_path / 'null'
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        return node
    return pathlib.Path('/dev/null')


def test_proc_output_leaves_no_other_output(tmp_path):
    proc = run('synthesize', HELLO, '-o', 'ok.bvh', '--csv', '/proc/x.csv', cwd=tmp_path)
    one_line_error(proc, '/proc/x.csv')
    assert not (tmp_path / 'ok.bvh').exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize('target, words', [('missing/out.bvh', ('missing/out.bvh', 'mkdir')),
                                           ('.', ('directory',)),
                                           ('/proc/self/status', ('/proc/self/status',))])
def test_bad_targets_one_line(tmp_path, target, words):
    one_line_error(run('synthesize', HELLO, '-o', target, cwd=tmp_path), *words)
    assert leftovers(tmp_path) == []


def test_device_node_is_refused_and_kept(tmp_path, device_node):
    for args in (('synthesize', HELLO, '--npz', device_node),
                 ('train', '--audio', HELLO, '--bvh', 'x.bvh', '-o', device_node)):
        one_line_error(run(*args, cwd=tmp_path), device_node, 'character device')
        assert stat.S_ISCHR(os.stat(device_node).st_mode)


def test_npz_is_written_under_the_name_reported(tmp_path):
    proc = run('synthesize', HELLO, '--npz', 'out.data', '--csv', 'out.csv', cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'out.data' in proc.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.csv', 'out.data']
    with np.load(tmp_path / 'out.data', allow_pickle=False) as data:
        assert len(data['times']) == len(data['positions']) > 0


def test_export_bag_targets(tmp_path):
    one_line_error(run('export-bag', HELLO, '-o', 'no/bag', cwd=tmp_path), 'no/bag')
    (tmp_path / 'bag').mkdir()
    one_line_error(run('export-bag', HELLO, '-o', 'bag', cwd=tmp_path), 'bag', 'exists')
    assert leftovers(tmp_path) == []


def test_failed_run_leaves_nothing(tmp_path):
    a, b = tmp_path / 'a.csv', tmp_path / 'b.csv'
    with pytest.raises(RuntimeError), atomic_outputs(a, b) as (ta, tb):
        pathlib.Path(ta).write_text('partial')
        raise RuntimeError('the run failed half way')
    assert list(tmp_path.iterdir()) == []


def test_failed_rename_removes_the_outputs_already_renamed(tmp_path):
    a, b = tmp_path / 'a.csv', tmp_path / 'b.csv'
    with pytest.raises(OutputError, match='b.csv'), atomic_outputs(a, b) as (ta, tb):
        pathlib.Path(ta).write_text('a')
        pathlib.Path(tb).write_text('b')
        b.mkdir()           # b turns into a folder before the end of the run
    assert sorted(p.name for p in tmp_path.iterdir()) == ['b.csv']


def test_good_run_replaces_regular_file_and_keeps_stdout(tmp_path):
    out = tmp_path / 'x.txt'
    out.write_text('old')
    with atomic_outputs(out, '-', None) as (tmp, dash, none):
        assert (dash, none) == ('-', None) and pathlib.Path(tmp).parent == tmp_path
        pathlib.Path(tmp).write_text('new')
    assert out.read_text() == 'new' and leftovers(tmp_path) == []


def test_symlink_replaces_its_target(tmp_path):
    real = tmp_path / 'real.txt'
    real.write_text('old')
    (tmp_path / 'link.txt').symlink_to(real)
    assert check_target(tmp_path / 'link.txt') == real


def test_same_path_twice_is_refused(tmp_path):
    with pytest.raises(OutputError, match='same file'):
        with atomic_outputs(tmp_path / 'a', tmp_path / 'a'):
            pass


def test_text_and_figure_outputs_are_complete_or_absent(tmp_path):
    from gesture_synth.atomic import write_text
    from gesture_synth.evaluation.plots import bar_table
    path = write_text(tmp_path / 'table.md', 'a table\n')
    assert path.read_text() == 'a table\n' and sorted(os.listdir(tmp_path)) == ['table.md']
    with pytest.raises(TypeError):
        write_text(tmp_path / 'half.md', None)                  # fails while writing
    png = bar_table({'score': {'a': 1.0, 'b': 2.0}}, tmp_path / 'bars.png', title='t')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    with pytest.raises(Exception):
        bar_table({'score': {'a': 1.0}}, tmp_path / 'bars.nosuchformat', title='t')
    assert sorted(os.listdir(tmp_path)) == ['bars.png', 'table.md']      # nothing half-written


def reference_write_csv(traj, path):
    """Write the CSV as write_csv_file did before its bulk formatting: a writerow per row."""
    import csv
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['time_s', 'label'] + list(traj.joint_names))
        for t, lab, row in zip(traj.times, traj.labels, traj.positions):
            w.writerow([f'{t:.4f}', int(lab)] + [f'{v:.6f}' for v in row])


@pytest.mark.parametrize('n, window', [(0, 5), (1, 5), (23, 5), (40, 8192)])
def test_csv_is_the_writerow_text(rng, tmp_path, n, window):
    from gesture_synth.motion.trajectory import Trajectory
    from gesture_synth.outputs.files import write_csv_file
    names = ['LeftArm_Zrotation', 'odd, "name"', 'j2']
    pos = rng.normal(scale=2.0, size=(n, 3))
    pos[rng.random((n, 3)) < 0.2] = -1e-9           # prints as -0.000000
    traj = Trajectory(names, np.arange(n) / 30.0 + 1e-5, pos, rng.integers(-1, 40, n))
    write_csv_file(traj, tmp_path / 'new.csv', window=window)
    reference_write_csv(traj, tmp_path / 'old.csv')
    assert (tmp_path / 'new.csv').read_bytes() == (tmp_path / 'old.csv').read_bytes()
