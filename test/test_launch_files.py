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

"""Static checks of launch/*.launch.py (launch itself is not installable here): read with ast."""

import ast
import pathlib

import pytest
import yaml

REPO = pathlib.Path(__file__).resolve().parents[1]
LAUNCH = sorted((REPO / 'launch').glob('*.launch.py'))
#: Executables of other packages that the launch files may start.
FOREIGN = {('robot_state_publisher', 'robot_state_publisher'), ('rviz2', 'rviz2'),
           ('audio_capture', 'audio_capture_node')}


def _setup_nodes() -> dict:
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'NODES' for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py has no NODES dict')


def _calls(tree, name):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if (isinstance(f, ast.Name) and f.id == name) or (
                    isinstance(f, ast.Attribute) and f.attr == name):
                yield node


def _kw(call, name):
    for k in call.keywords:
        if k.arg == name:
            return ast.literal_eval(k.value) if isinstance(k.value, ast.Constant) else k.value
    return None


def _share_files(tree):
    """Yield the files named as os.path.join(share, 'folder', 'file')."""
    for call in _calls(tree, 'join'):
        args = call.args
        if args and isinstance(args[0], ast.Name) and args[0].id == 'share':
            yield pathlib.Path(*[ast.literal_eval(a) for a in args[1:]])


def _param_keys(path: str) -> set:
    return set(yaml.safe_load((REPO / path).read_text()))


def test_there_are_the_three_launch_files():
    assert {p.name for p in LAUNCH} >= {'file_to_rviz.launch.py',
                                        'audio_capture_to_rviz.launch.py',
                                        'dynamixel_arms.launch.py', 'say_to_rviz.launch.py'}


@pytest.mark.parametrize('path', LAUNCH, ids=[p.name for p in LAUNCH])
def test_launch_file_is_consistent(path):
    tree = ast.parse(path.read_text())
    nodes = _setup_nodes()
    param_nodes = _param_keys('config/gesture_synth.yaml') | _param_keys('config/dynamixel.yaml')
    # every executable exists
    started = list(_calls(tree, 'Node')) + list(_calls(tree, 'LifecycleNode'))
    assert started
    for call in started:
        pkg, exe, name = _kw(call, 'package'), _kw(call, 'executable'), _kw(call, 'name')
        if pkg == 'gesture_synth':
            assert exe in nodes, f'{exe} is not an entry point of setup.py'
            assert name in param_nodes, f'node name {name} is not a parameter-file key'
        else:
            assert (pkg, exe) in FOREIGN, (pkg, exe)
    # every file it names exists in the source tree (installed under share/gesture_synth)
    files = list(_share_files(tree))
    assert files
    for rel in files:
        assert (REPO / rel).is_file(), f'{rel} does not exist'
    # every LaunchConfiguration is declared, and every declared argument has a default
    used = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'LaunchConfiguration')}
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'DeclareLaunchArgument')}
    assert used <= declared, f'undeclared: {used - declared}'
    assert {'model', 'config', 'urdf'} <= declared
    for c in _calls(tree, 'DeclareLaunchArgument'):
        assert _kw(c, 'default_value') is not None, ast.literal_eval(c.args[0])
    compile(path.read_text(), str(path), 'exec')  # valid Python


def test_parameter_file_names_every_gesture_synth_node():
    keys = _param_keys('config/gesture_synth.yaml')
    assert keys == {'audio_source', 'prosody_node', 'decoder_node', 'player_node',
                    'gesture_pipeline', 'speech_gestures'}
    cfg = yaml.safe_load((REPO / 'config' / 'gesture_synth.yaml').read_text())
    for name, body in cfg.items():
        assert set(body) == {'ros__parameters'}, name
        for key in body['ros__parameters']:
            assert key == key.lower() and ' ' not in key, key
    dec = cfg['decoder_node']['ros__parameters']
    assert (dec['alpha'], dec['beta'], dec['amplitude']) == (0.2, 0.5, 1.0)
    assert cfg['player_node']['ros__parameters']['publish_rate_hz'] == 50.0


def test_rviz_config_shows_the_avatar():
    rviz = yaml.safe_load((REPO / 'urdf' / 'avatar.rviz').read_text())
    manager = rviz['Visualization Manager']
    from gesture_synth.kinematics import load_urdf
    assert manager['Global Options']['Fixed Frame'] == load_urdf(
        str(REPO / 'urdf' / 'avatar.urdf')).root
    displays = {d['Class']: d for d in manager['Displays']}
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Source'] == 'Topic'
    assert model['Description Topic']['Value'] == '/robot_description'
    assert 'rviz_default_plugins/TF' in displays
