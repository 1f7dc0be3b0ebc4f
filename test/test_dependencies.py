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

"""Declared dependencies are the imported ones: setup.py and package.xml, both ways.

The imports are read with ast from the package's sources (every ``import`` and ``from``,
at any depth, so that lazily imported optional tools count too) and from the tests and
benchmarks; stdlib modules and the package itself are left out.
"""

import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import yaml

REPO = pathlib.Path(__file__).resolve().parents[1]
#: Import name -> (pip distribution, rosdep key) of the Python packages.
PYTHON = {
    'numpy': ('numpy', 'python3-numpy'),
    'scipy': ('scipy', 'python3-scipy'),
    'sklearn': ('scikit-learn', 'python3-sklearn'),
    'hmmlearn': ('hmmlearn', 'python3-hmmlearn-pip'),
    'numba': ('numba', 'python3-numba-pip'),
    'soundfile': ('soundfile', 'python3-soundfile'),
    'yaml': ('PyYAML', 'python3-yaml'),
    'tqdm': ('tqdm', 'python3-tqdm'),
    'joblib': ('joblib', 'python3-joblib'),
    'threadpoolctl': ('threadpoolctl', 'python3-threadpoolctl'),
    'dask': ('dask', None),
    'matplotlib': ('matplotlib', 'python3-matplotlib'),
    'PIL': ('Pillow', 'python3-pil'),
    'sounddevice': ('sounddevice', 'python3-sounddevice-pip'),
    'dynamixel_sdk': ('dynamixel-sdk', 'dynamixel_sdk'),
    'imageio_ffmpeg': ('imageio-ffmpeg', None),
    'rosbags': ('rosbags', 'python3-rosbags-pip'),
    'yourdfpy': ('yourdfpy', None),
    'parselmouth': ('praat-parselmouth', None),
    'librosa': ('librosa', None),
    'gaussian_hsmm': ('gaussian-hsmm', None),
    'catkin_pkg': ('catkin_pkg', None),
    'pytest': ('pytest', None),
}
#: ROS packages: their import name is their package.xml name. Test-only ones come from
#: scripts/setup_ros.sh (ROS wheels), not from pip extras.
ROS_TEST_ONLY = {'action_msgs', 'ament_flake8', 'ament_pep257', 'ament_package',
                 'lifecycle_msgs', 'unique_identifier_msgs'}
#: Keys of rosdep/gesture_synth.yaml: the ones rosdep's python.yaml lacks on noble.
LOCAL_KEYS = {'python3-hmmlearn-pip', 'python3-numba-pip', 'python3-rosbags-pip',
              'espeak-ng'}


def _imports(folders) -> set:
    names = set()
    for folder in folders:
        for path in (REPO / folder).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    names |= {a.name.split('.')[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split('.')[0])
    local = {p.stem for f in folders for p in (REPO / f).rglob('*.py')}
    return {n for n in names if n not in sys.stdlib_module_names and n not in local
            and n != 'gesture_synth'}


def _setup_requirements():
    tree = ast.parse((REPO / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'setup')
    kw = {k.arg: k.value for k in call.keywords}
    dist = re.compile(r'[A-Za-z0-9_.-]+')
    runtime = {dist.match(r).group() for r in ast.literal_eval(kw['install_requires'])}
    extras = {name: {dist.match(r).group() for r in reqs}
              for name, reqs in ast.literal_eval(kw['extras_require']).items()}
    return runtime, extras


def _exec_depends() -> set:
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text for e in root.findall('exec_depend')}


def test_install_requires_is_what_the_package_imports():
    runtime, extras = _setup_requirements()
    used = _imports(['gesture_synth'])
    ros = {n for n in used if n not in PYTHON}
    assert all(n not in PYTHON for n in ros)
    python = {PYTHON[n][0] for n in used if n in PYTHON}
    optional = set().union(*(v for k, v in extras.items() if k != 'dev'))
    assert runtime <= python, f'declared but never imported: {runtime - python}'
    assert optional <= python, f'extras never imported: {optional - python}'
    assert python <= runtime | optional, f'imported, undeclared: {python - runtime - optional}'
    assert not runtime & optional


def test_dev_extra_covers_what_tests_and_benchmarks_import():
    runtime, extras = _setup_requirements()
    used = _imports(['test', 'benchmarks'])
    unknown = {n for n in used if n not in PYTHON} - ROS_TEST_ONLY - _exec_depends()
    assert not unknown, f'imports of no known package: {unknown}'
    python = {PYTHON[n][0] for n in used if n in PYTHON}
    assert python <= runtime | extras['dev'], python - runtime - extras['dev']


def test_package_xml_names_every_runtime_dependency_by_its_rosdep_key():
    runtime, extras = _setup_requirements()
    deps = _exec_depends()
    used = _imports(['gesture_synth'])
    by_dist = {d: key for d, key in PYTHON.values()}
    for dist in runtime | extras['dynamixel'] | extras['mic'] | extras['speaker'] | extras['bag']:
        assert by_dist[dist] in deps, f'{dist}: package.xml lacks {by_dist[dist]}'
    ros = {n for n in used if n not in PYTHON}
    assert ros <= deps, f'ROS packages imported but not exec_depend: {ros - deps}'
    launch = {'launch', 'launch_ros', 'robot_state_publisher', 'rviz2', 'audio_capture'}
    python_keys = {key for key in deps if key.startswith('python3-')}
    assert python_keys <= {by_dist[d]
                           for d in runtime | extras['mic'] | extras['speaker'] | extras['bag']}
    assert deps - python_keys <= ros | launch | {'dynamixel_sdk', 'espeak-ng'}


def test_local_rosdep_file_defines_the_keys_rosdep_lacks():
    rules = yaml.safe_load((REPO / 'rosdep' / 'gesture_synth.yaml').read_text())
    assert set(rules) == LOCAL_KEYS
    for key, rule in rules.items():
        if key.endswith('-pip'):
            dist = key[len('python3-'):-len('-pip')]
            for distro in ('debian', 'ubuntu'):
                assert rule[distro]['pip']['packages'] == [dist], key
    assert LOCAL_KEYS <= _exec_depends()


def test_export_bag_without_rosbags_says_which_extra_in_one_line(monkeypatch, tmp_path, capsys):
    """The bag extra is optional: without it, export-bag names it before doing any work."""
    from gesture_synth.cli import main
    monkeypatch.setitem(sys.modules, 'rosbags', None)        # as if not installed
    out = tmp_path / 'bag'
    assert main(['export-bag', str(REPO / 'examples' / 'hello.wav'), '-o', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and not out.exists()
    assert "needs the rosbags package, which is not installed: pip install " \
        "'gesture_synth[bag]' (the `bag` extra)" in err
