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

"""Checks of launch/*.launch.py without launch (not installable here): ast, and a stub."""

import ast
import pathlib
import sys

import pytest
import yaml

from gesture_synth.launch_arguments import CHAIN as CHAIN_ARGS, ShareFile, SOURCES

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
    """Yield the files named as PathJoinSubstitution([share, 'folder', 'file'])."""
    for call in _calls(tree, 'PathJoinSubstitution'):
        parts = call.args[0].elts
        if isinstance(parts[0], ast.Name) and parts[0].id == 'share' \
                and all(isinstance(p, ast.Constant) for p in parts[1:]):
            yield pathlib.Path(*[ast.literal_eval(a) for a in parts[1:]])


def _param_keys(path: str) -> set:
    return set(yaml.safe_load((REPO / path).read_text()))


def _declared(path: pathlib.Path) -> dict:
    """Return {argument name: its DeclareLaunchArgument}, as the file declares them (stub)."""
    return {a.args[0]: a for a in _description(path)
            if type(a).__name__ == 'DeclareLaunchArgument'}


CHAIN = REPO / 'launch' / 'gesture_chain.launch.py'
WRAPPERS = [p for p in LAUNCH if p != CHAIN]
#: The node that each on/off argument of the chain starts.
FLAGS = {'rviz': 'rviz2', 'robot_state_publisher': 'robot_state_publisher',
         'dynamixel': 'dynamixel_arms'}


def test_there_are_the_launch_files():
    assert {p.name for p in WRAPPERS} >= {'file_to_rviz.launch.py',
                                          'audio_capture_to_rviz.launch.py',
                                          'dynamixel_arms.launch.py', 'say_to_rviz.launch.py'}
    assert CHAIN.is_file()


@pytest.mark.parametrize('path', LAUNCH, ids=[p.name for p in LAUNCH])
def test_launch_file_is_consistent(path):
    tree = ast.parse(path.read_text())
    # every LaunchConfiguration is declared, and every declared argument has a default
    used = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'LaunchConfiguration')
            if isinstance(c.args[0], ast.Constant)}
    used |= {r.args[0] for r in _recorded(_description(path))
             if type(r).__name__ == 'LaunchConfiguration'}
    declared = _declared(path)
    assert used <= set(declared), f'undeclared: {used - set(declared)}'
    for name, a in declared.items():
        assert a.kwargs.get('default_value') is not None, name
        assert set(a.kwargs) <= {'default_value', 'description', 'choices'}, name
    compile(path.read_text(), str(path), 'exec')  # valid Python


def test_chain_starts_existing_nodes_with_existing_files():
    tree = ast.parse(CHAIN.read_text())
    nodes = _setup_nodes()
    param_nodes = _param_keys('config/gesture_synth.yaml') | _param_keys('config/dynamixel.yaml')
    started = list(_calls(tree, 'Node')) + list(_calls(tree, 'LifecycleNode'))
    assert len(started) == 11
    for call in started:
        pkg, exe, name = _kw(call, 'package'), _kw(call, 'executable'), _kw(call, 'name')
        if pkg == 'gesture_synth':
            assert exe in nodes, f'{exe} is not an entry point of setup.py'
            assert name in param_nodes, f'node name {name} is not a parameter-file key'
        else:
            assert (pkg, exe) in FOREIGN, (pkg, exe)
    # every file it names exists in the source tree (installed under share/gesture_synth)
    files = set(_share_files(tree)) | {pathlib.Path(*a.default.parts) for a in CHAIN_ARGS
                                       if isinstance(a.default, ShareFile)}
    assert files == {pathlib.Path('config/gesture_synth.yaml'),
                     pathlib.Path('config/dynamixel.yaml'), pathlib.Path('urdf/avatar.urdf'),
                     pathlib.Path('config/rest_pose.yaml'),
                     pathlib.Path('urdf/avatar.rviz'), pathlib.Path('examples/hello.wav')}
    for rel in files:
        assert (REPO / rel).is_file(), f'{rel} does not exist'
    declared = _declared(CHAIN)
    assert {'model', 'config', 'urdf', 'wav', 'voice', 'source', 'rviz',
            'robot_state_publisher', 'dynamixel', 'dynamixel_config', 'dynamixel_port',
            'dynamixel_baud', 'dynamixel_autostart', 'rest_pose', 'play_audio',
            'playout_delay'} == set(declared)
    for flag, exe in FLAGS.items():
        # the node's condition is exactly IfCondition(LaunchConfiguration(flag))
        (node,) = [c for c in started if _kw(c, 'executable') == exe]
        cond = _kw(node, 'condition')
        assert isinstance(cond, ast.Call) and cond.func.id == 'IfCondition'
        assert cond.args[0].func.id == 'LaunchConfiguration'
        assert ast.literal_eval(cond.args[0].args[0]) == flag


#: What each wrapper passes to the chain, besides its own arguments (dynamixel_arms' renamed
#: servo bus and view arguments, checked below).
PASSED = {'file_to_rviz.launch.py': {'source': 'file'},
          'say_to_rviz.launch.py': {'source': 'say'},
          'audio_capture_to_rviz.launch.py': {'source': 'audio_capture'},
          'dynamixel_arms.launch.py': {'source': 'file', 'dynamixel': 'true'}}


def test_every_wrapper_is_named_with_what_it_passes():
    assert set(PASSED) == {p.name for p in WRAPPERS}
    assert {passed['source'] for passed in PASSED.values()} == set(SOURCES)


@pytest.mark.parametrize('path', WRAPPERS, ids=[p.name for p in WRAPPERS])
def test_wrapper_includes_the_chain_with_its_source_and_repeats_no_node(path):
    tree = ast.parse(path.read_text())
    assert not list(_calls(tree, 'Node')) and not list(_calls(tree, 'LifecycleNode'))
    (include,) = [a for a in _description(path)
                  if type(a).__name__ == 'IncludeLaunchDescription']
    source = include.args[0]
    assert type(source).__name__ == 'PythonLaunchDescriptionSource'
    assert pathlib.Path(_resolve(source.args[0], {})) == CHAIN
    passed = dict(include.kwargs['launch_arguments'])
    assert set(passed) <= set(_declared(CHAIN))
    fixed = {k: v for k, v in passed.items() if isinstance(v, str)}
    assert fixed == PASSED[path.name]
    given = {k: v.args[0] for k, v in passed.items() if not isinstance(v, str)}
    if path.name == 'dynamixel_arms.launch.py':
        from gesture_synth.launch_arguments import ARMS_PASS
        assert given == {chain: own for own, chain in ARMS_PASS.items()}
    else:
        assert not given and set(_declared(path)) == set()    # all the chain's own


def test_the_include_imports_launch_only_when_called(monkeypatch):
    """gesture_synth.launch_chain imports without launch; its functions build the include."""
    import importlib
    for name in ('launch', 'launch_ros', 'gesture_synth.launch_chain'):
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.setitem(sys.modules, 'launch', None)          # as where it is not installed
    chain = importlib.import_module('gesture_synth.launch_chain')
    with pytest.raises(ImportError):
        chain.chain_with_source('say')
    from unittest import mock
    with mock.patch.dict(sys.modules, _stub_modules()):
        (include,) = chain.chain_with_source('say').args[0]
    assert dict(include.kwargs['launch_arguments']) == {'source': 'say'}


# ------------------------------------------------- the launch files, evaluated on a stub
# launch and launch_ros are not installable here: a stub of the few classes the files use
# records what they are given, and a small evaluator resolves the substitutions and
# conditions as launch does (LaunchConfiguration from the arguments, a declared default
# unless the argument is given, launch_arguments of an include over the parent's,
# PythonExpression as eval of its joined text, IfCondition true for 'true', an
# OpaqueFunction called with a context whose launch_configurations are the arguments).

class _Recorder:

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub_modules() -> dict:
    import types
    names = {'launch': ['LaunchDescription'],
             'launch.actions': ['DeclareLaunchArgument', 'IncludeLaunchDescription',
                                'OpaqueFunction'],
             'launch.conditions': ['IfCondition'],
             'launch.substitutions': ['Command', 'LaunchConfiguration',
                                      'PathJoinSubstitution', 'PythonExpression'],
             'launch.launch_description_sources': ['PythonLaunchDescriptionSource'],
             'launch_ros.actions': ['LifecycleNode', 'Node'],
             'launch_ros.parameter_descriptions': ['ParameterValue'],
             'launch_ros.substitutions': ['FindPackageShare']}
    modules = {'launch_ros': types.ModuleType('launch_ros')}
    for mod, classes in names.items():
        m = types.ModuleType(mod)
        for cls in classes:
            setattr(m, cls, type(cls, (_Recorder,), {}))
        modules[mod] = m
    return modules


def _resolve(value, config: dict) -> str:
    """Return the text a substitution (or a list of them) stands for."""
    kind = type(value).__name__
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return ''.join(_resolve(v, config) for v in value)
    if kind == 'LaunchConfiguration':
        return config[value.args[0]]
    if kind == 'FindPackageShare':
        assert value.args == ('gesture_synth',)
        return str(REPO)                     # the source tree mirrors share/gesture_synth
    if kind == 'PathJoinSubstitution':
        return str(pathlib.Path(*[_resolve(v, config) for v in value.args[0]]))
    if kind == 'PythonExpression':
        return str(eval(_resolve(value.args[0], config)))
    raise AssertionError(f'no rule for {kind}')


def _description(path: pathlib.Path) -> list:
    """Return the actions of the file's launch description, made with the stub."""
    import runpy
    from unittest import mock
    with mock.patch.dict(sys.modules, _stub_modules()):
        return runpy.run_path(str(path))['generate_launch_description']().args[0]


def _recorded(value):
    """Yield every stub object in value (actions, substitutions), nested ones too."""
    if isinstance(value, _Recorder):
        yield value
        yield from _recorded(list(value.args) + list(value.kwargs.values()))
    elif isinstance(value, dict):
        yield from _recorded(list(value.values()))
    elif isinstance(value, (list, tuple, type({}.items()))):
        for v in value:
            yield from _recorded(v)


def _launch(path: pathlib.Path, config: dict, monkeypatch) -> list:
    """Return the [(executable, node)] that ``ros2 launch path`` with config would start."""
    return _perform(_description(path), config, monkeypatch)


def _perform(actions, config: dict, monkeypatch) -> list:
    import types
    started = []
    for action in actions:
        kind = type(action).__name__
        if kind == 'DeclareLaunchArgument':
            name = action.args[0]
            if name not in config:
                config[name] = _resolve(action.kwargs['default_value'], config)
            choices = action.kwargs.get('choices')
            assert choices is None or config[name] in choices, (name, config[name])
        elif kind == 'IncludeLaunchDescription':
            inner = dict(config)
            for key, value in action.kwargs['launch_arguments']:
                inner[key] = _resolve(value, config)
            started += _launch(pathlib.Path(_resolve(action.args[0].args[0], config)), inner,
                               monkeypatch)
            config.update(inner)
        elif kind == 'OpaqueFunction':
            context = types.SimpleNamespace(launch_configurations=dict(config))
            started += _perform(action.kwargs['function'](context), config, monkeypatch)
        else:
            assert kind in ('Node', 'LifecycleNode'), kind
            cond = action.kwargs.get('condition')
            if cond is None or _resolve(cond.args[0], config).lower() == 'true':
                started.append((action.kwargs['executable'], action))
    return started


VIEW = {'robot_state_publisher', 'rviz2'}
CHAIN_NODES = {'prosody_node', 'decoder_node', 'player_node'}
SOUND = {'audio_player'}


@pytest.mark.parametrize('name, args, expected', [
    ('file_to_rviz', {}, {'audio_source'} | CHAIN_NODES | VIEW | SOUND),
    ('file_to_rviz', {'play_audio': 'false'}, {'audio_source'} | CHAIN_NODES | VIEW),
    ('file_to_rviz', {'rviz': 'false'},
     {'audio_source', 'robot_state_publisher'} | CHAIN_NODES | SOUND),
    ('file_to_rviz', {'rviz': 'false', 'robot_state_publisher': 'false'},
     {'audio_source'} | CHAIN_NODES | SOUND),
    ('audio_capture_to_rviz', {}, {'audio_capture_node'} | CHAIN_NODES | VIEW | SOUND),
    ('say_to_rviz', {}, {'speech_gestures', 'player_node'} | VIEW | SOUND),
    ('say_to_rviz', {'play_audio': 'false'}, {'speech_gestures', 'player_node'} | VIEW),
    ('say_to_rviz', {'rviz': 'false'}, {'speech_gestures', 'player_node',
                                        'robot_state_publisher'} | SOUND),
    ('dynamixel_arms', {}, {'audio_source', 'dynamixel_arms'} | CHAIN_NODES | SOUND),
    ('dynamixel_arms', {'rviz': 'true', 'robot_state_publisher': 'true'},
     {'audio_source', 'dynamixel_arms'} | CHAIN_NODES | VIEW | SOUND),
    ('gesture_chain', {'source': 'say', 'dynamixel': 'true', 'rviz': 'false'},
     {'speech_gestures', 'player_node', 'dynamixel_arms', 'robot_state_publisher'} | SOUND),
])
def test_arguments_select_the_nodes(name, args, expected, monkeypatch):
    started = _launch(REPO / 'launch' / f'{name}.launch.py', dict(args), monkeypatch)
    assert sorted(exe for exe, _ in started) == sorted(expected)


@pytest.mark.parametrize('name, args', [('file_to_rviz', {'rviz': 'yes'}),
                                        ('say_to_rviz', {'play_audio': 'on'}),
                                        ('dynamixel_arms', {'robot_state_publisher': '1'}),
                                        ('gesture_chain', {'source': 'microphone'})])
def test_arguments_outside_their_choices_are_refused(name, args, monkeypatch):
    with pytest.raises(AssertionError, match=next(iter(args))):
        _launch(REPO / 'launch' / f'{name}.launch.py', dict(args), monkeypatch)


def test_arguments_reach_the_nodes(monkeypatch):
    config = {'wav': '/tmp/speech.wav', 'model': '/tmp/m.npz'}
    started = dict(_launch(REPO / 'launch' / 'file_to_rviz.launch.py', config, monkeypatch))
    source = started['audio_source'].kwargs['parameters']
    assert _resolve(source[0], config) == str(REPO / 'config' / 'gesture_synth.yaml')
    assert _resolve(source[1]['file'], config) == '/tmp/speech.wav'
    assert _resolve(started['decoder_node'].kwargs['parameters'][1]['model'], config) == \
        '/tmp/m.npz'
    assert _resolve(started['player_node'].kwargs['parameters'][1]['urdf'], config) == \
        str(REPO / 'urdf' / 'avatar.urdf')
    assert _resolve(started['rviz2'].kwargs['arguments'][1], config) == \
        str(REPO / 'urdf' / 'avatar.rviz')
    remap = started['prosody_node'].kwargs['remappings'][0]
    assert (remap[0], _resolve(remap[1], config)) == ('audio', 'audio')
    config = {}
    mic = dict(_launch(REPO / 'launch' / 'audio_capture_to_rviz.launch.py', config, monkeypatch))
    remap = mic['prosody_node'].kwargs['remappings'][0]
    assert (remap[0], _resolve(remap[1], config)) == ('audio', 'audio_stamped')
    config = {}
    arms = dict(_launch(REPO / 'launch' / 'dynamixel_arms.launch.py', config, monkeypatch))
    assert _resolve(arms['dynamixel_arms'].kwargs['parameters'][0], config) == \
        str(REPO / 'config' / 'dynamixel.yaml')


@pytest.mark.parametrize('args, overrides', [
    ({}, {'autostart': True}),
    ({'port': '/dev/pts/7', 'baud': '57600'},
     {'autostart': True, 'port': '/dev/pts/7', 'baud': 57600}),
    ({'autostart': 'false', 'port': '/dev/ttyACM0'}, {'autostart': False, 'port': '/dev/ttyACM0'}),
])
def test_dynamixel_arguments_reach_the_arms(args, overrides, monkeypatch):
    """port:= and baud:= override the parameter file's only when given; autostart always."""
    config = dict(args)
    arms = dict(_launch(REPO / 'launch' / 'dynamixel_arms.launch.py', config, monkeypatch))
    params = arms['dynamixel_arms'].kwargs['parameters']
    assert _resolve(params[0], config) == str(REPO / 'config' / 'dynamixel.yaml')
    assert params[1] == {**overrides, 'urdf': str(REPO / 'urdf' / 'avatar.urdf'),
                         'rest_pose': str(REPO / 'config' / 'rest_pose.yaml')}


def test_a_bad_baud_is_refused_in_one_line(monkeypatch):
    with pytest.raises(ValueError, match=r"'fast' \(baud:=, dynamixel_baud:=\) is not a whole "
                                         r'number of bit/s; e.g. baud:=1000000'):
        _launch(REPO / 'launch' / 'dynamixel_arms.launch.py', {'baud': 'fast'}, monkeypatch)


def test_dynamixel_launch_arguments_are_node_parameters():
    """What the launch files set on dynamixel_arms, the node declares (a typo is no-op)."""
    tree = ast.parse((REPO / 'gesture_synth' / 'nodes' / 'dynamixel_node.py').read_text())
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'declare_parameter')
                if isinstance(c.args[0], ast.Constant)}
    top = next(ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
               and any(getattr(t, 'id', '') == 'TOP_LEVEL' for t in n.targets))
    assert {'autostart', 'urdf'} <= declared and {'port', 'baud'} <= set(top)


def test_every_node_that_rests_the_arms_gets_the_one_rest_pose(monkeypatch):
    """player_node, speech_gestures and dynamixel_arms get the same rest_pose:= file."""
    config = {'source': 'say', 'dynamixel': 'true', 'rest_pose': '/tmp/rest.yaml'}
    started = dict(_launch(REPO / 'launch' / 'gesture_chain.launch.py', config, monkeypatch))
    for name in ('player_node', 'speech_gestures', 'dynamixel_arms'):
        (given,) = [p for p in started[name].kwargs['parameters'] if isinstance(p, dict)]
        assert _resolve(given['rest_pose'], config) == '/tmp/rest.yaml', name


def _param(node, name: str, config: dict):
    """Return what a started node's parameter ``name`` is: its override, else the file's."""
    params = node.kwargs['parameters']
    for layer in reversed(params[1:]):
        if name in layer:
            value = layer[name]
            if isinstance(value, (bool, int, float)):
                return value
            return yaml.safe_load(_resolve(value, config))
    cfg = yaml.safe_load(pathlib.Path(_resolve(params[0], config)).read_text())
    return cfg[node.kwargs['name']]['ros__parameters'].get(name)


@pytest.mark.parametrize('name, args, sound_s, motion_s', [
    ('say_to_rviz', {}, 0.25, 0.25),                    # audio_player: stamp + 0.25 + lag 0
    ('say_to_rviz', {'playout_delay': '0.4'}, 0.4, 0.4),
    ('say_to_rviz', {'play_audio': 'false'}, None, 0.0),
    ('file_to_rviz', {}, 1.25, 0.25),                    # + the live chain's lag_s, 1 s
    ('audio_capture_to_rviz', {'playout_delay': '1'}, 2.0, 1.0),
    ('file_to_rviz', {'play_audio': 'false'}, None, 0.0),
])
def test_sound_and_motion_are_delayed_alike(name, args, sound_s, motion_s, monkeypatch):
    # the sound is heard at stamp + lag + playout delay, the motion played at its stamp
    # (speech + lag on the live chain) + the same playout delay
    config = dict(args)
    started = dict(_launch(REPO / 'launch' / f'{name}.launch.py', config, monkeypatch))
    player = started['player_node']
    assert _param(player, 'delay_s', config) == motion_s
    assert isinstance(_param(player, 'delay_s', config), float)    # a double, as declared
    if sound_s is None:
        assert 'audio_player' not in started
        return
    audio = started['audio_player']
    heard = _param(audio, 'playout_delay_s', config) + _param(audio, 'lag_s', config)
    assert heard == pytest.approx(sound_s)
    if name != 'say_to_rviz':
        decoder = started['decoder_node']
        assert _param(audio, 'lag_s', config) == _param(decoder, 'lag_s', config)
        remap = audio.kwargs['remappings'][0]
        assert (remap[0], _resolve(remap[1], config)) == \
            ('audio', 'audio_stamped' if 'capture' in name else 'audio')


def test_launch_delay_default_is_the_parameter_files():
    chain = _declared(CHAIN)
    cfg = yaml.safe_load((REPO / 'config' / 'gesture_synth.yaml').read_text())
    assert float(chain['playout_delay'].kwargs['default_value']) == \
        cfg['audio_player']['ros__parameters']['playout_delay_s']


def test_parameter_file_names_every_gesture_synth_node():
    keys = _param_keys('config/gesture_synth.yaml')
    assert keys == {'audio_source', 'prosody_node', 'decoder_node', 'player_node',
                    'gesture_pipeline', 'speech_gestures', 'audio_player'}
    cfg = yaml.safe_load((REPO / 'config' / 'gesture_synth.yaml').read_text())
    for name, body in cfg.items():
        assert set(body) == {'ros__parameters'}, name
        for key in body['ros__parameters']:
            assert key == key.lower() and ' ' not in key, key
    dec = cfg['decoder_node']['ros__parameters']
    assert (dec['alpha'], dec['beta'], dec['amplitude']) == (0.2, 0.5, 1.0)
    assert cfg['player_node']['ros__parameters']['publish_rate_hz'] == 50.0


def test_parameter_file_blends_and_gaps_are_the_cores_defaults():
    """blend_s, gap_s, lead_s: the file states the core's defaults (their one home)."""
    from gesture_synth.robot.blend_defaults import BLEND_S
    from gesture_synth.synthesis.utterance_defaults import GAP_S, LEAD_S
    cfg = yaml.safe_load((REPO / 'config' / 'gesture_synth.yaml').read_text())
    say = cfg['speech_gestures']['ros__parameters']
    assert cfg['player_node']['ros__parameters']['blend_s'] == BLEND_S
    assert (say['blend_s'], say['gap_s'], say['lead_s']) == (BLEND_S, GAP_S, LEAD_S)
    from gesture_synth.synthesis.utterance_defaults import CONTEXT_S
    assert say['context_s'] == CONTEXT_S
    assert cfg['gesture_pipeline']['ros__parameters']['context_s'] == CONTEXT_S
    for node in ('gesture_pipeline', 'prosody_node', 'decoder_node'):
        assert cfg[node]['ros__parameters']['remember_voice'] is False, node


def test_rviz_config_shows_the_avatar():
    rviz = yaml.safe_load((REPO / 'urdf' / 'avatar.rviz').read_text())
    manager = rviz['Visualization Manager']
    from gesture_synth.robot.kinematics import load_urdf
    assert manager['Global Options']['Fixed Frame'] == load_urdf(
        str(REPO / 'urdf' / 'avatar.urdf')).root
    displays = {d['Class']: d for d in manager['Displays']}
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Source'] == 'Topic'
    assert model['Description Topic']['Value'] == '/robot_description'
    assert 'rviz_default_plugins/TF' in displays


# ------------------------------------------------- the arguments' one home (pure data)

def test_the_chain_declares_its_arguments_from_the_data_in_order():
    from gesture_synth.launch_arguments import ARMS
    for path, arguments in ((CHAIN, CHAIN_ARGS),
                            (REPO / 'launch' / 'dynamixel_arms.launch.py', ARMS)):
        declared = list(_declared(path).values())
        assert [d.args[0] for d in declared] == [a.name for a in arguments]
        for d, a in zip(declared, arguments):
            assert d.kwargs['description'] == a.description
            assert d.kwargs.get('choices') == (None if a.choices is None else list(a.choices))


def test_every_argument_is_named_once_described_and_defaults_to_a_choice():
    from gesture_synth.launch_arguments import ARMS
    for arguments in (CHAIN_ARGS, ARMS):
        names = [a.name for a in arguments]
        assert len(set(names)) == len(names)
        for a in arguments:
            assert a.description.endswith('.') and a.description[0].isupper() \
                or a.description.startswith('espeak-ng'), a.name
            assert a.choices is None or a.default in a.choices, a.name


def test_the_arms_arguments_are_the_chains_servo_bus_ones_renamed():
    from gesture_synth.launch_arguments import ARMS, ARMS_PASS
    chain = {a.name: a for a in CHAIN_ARGS}
    arms = {a.name: a for a in ARMS}
    assert set(arms) == set(ARMS_PASS) == {'rviz', 'robot_state_publisher', 'port', 'baud',
                                           'autostart'}
    for own, passed in ARMS_PASS.items():
        assert (arms[own].description, arms[own].choices) == \
            (chain[passed].description, chain[passed].choices)
    assert (arms['rviz'].default, arms['robot_state_publisher'].default) == ('false', 'false')
    assert (arms['port'].default, arms['autostart'].default) == ('', 'true')   # the chain's


def test_declare_gives_each_argument_to_the_launch_api_and_resolves_share_files():
    from gesture_synth.launch_arguments import Argument, declare
    args = [Argument('a', 'x', 'A.', ('x', 'y')),
            Argument('f', ShareFile(('config', 'f.yaml')), 'F.')]
    made = declare(args, lambda *a, **kw: (a, kw), lambda parts: '/share/' + '/'.join(parts))
    assert made == [(('a',), {'default_value': 'x', 'description': 'A.',
                              'choices': ['x', 'y']}),
                    (('f',), {'default_value': '/share/config/f.yaml', 'description': 'F.'})]
    with pytest.raises(ValueError, match=r"'f' is a file under the share folder "
                                         r'\(config/f.yaml\): pass share_file'):
        declare(args, lambda *a, **kw: None)
