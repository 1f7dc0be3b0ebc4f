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

"""The package layout keeps its promises: imports run one way between stages, nodes are apart.

Read from the source with ``ast`` (every import statement, function-level ones included),
so a lazy import inside a function cannot hide a cycle.
"""

import ast
import pathlib
import re

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'gesture_synth'
#: Each stage may import only stages of a lower rank (or itself).
RANK = {
    '__init__': 0, 'errors': 0,
    'timing': 1, 'resources': 1, 'atomic': 1, 'process_exit': 1, 'allocator': 1,
    'kernels': 1,
    'audio': 2, 'motion': 2,
    'model': 3, 'robot': 3,
    'synthesis': 4,
    'evaluation': 5, 'outputs': 5,
    'corpus': 6,
    'nodes': 7, 'say': 7, 'performance': 7, 'launch_arguments': 7,
    'synthesizer': 7, 'hsmm': 7, 'hsmm_incremental': 7,  # (public paths)
    'commands': 8, 'launch_chain': 8,
    'cli': 9,
}
ROS = ('rclpy', 'std_msgs', 'sensor_msgs', 'trajectory_msgs', 'audio_common_msgs',
       'diagnostic_msgs', 'rcl_interfaces', 'builtin_interfaces', 'lifecycle_msgs',
       'gesture_synth_interfaces', 'ament_index_python')


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
        yield path, '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: pathlib.Path) -> list:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
            out += [f'{node.module}.{a.name}' for a in node.names]
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names]
    return out


def _stage(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else '__init__'


def _is_module(name: str) -> bool:
    rel = pathlib.Path(*name.split('.')[1:])
    return (PACKAGE / rel).with_suffix('.py').is_file() or (PACKAGE / rel).is_dir()


@pytest.mark.parametrize('path,module', list(_modules()), ids=lambda v: str(v))
def test_imports_run_one_way_between_stages(path, module):
    stage = _stage(module)
    assert stage in RANK, f'{module}: stage {stage!r} is not in the layout (add it to RANK)'
    for name in _imports(path):
        if not name.startswith('gesture_synth.') or not _is_module(name):
            continue
        other = _stage(name)
        assert other == stage or RANK[other] < RANK[stage], \
            f'{module} imports {name}: {stage} (rank {RANK[stage]}) may not import {other}'


def test_no_relative_imports_and_no_ros_outside_nodes():
    for path, module in _modules():
        tree = ast.parse(path.read_text())
        assert not any(isinstance(n, ast.ImportFrom) and n.level for n in ast.walk(tree)), \
            f'{module}: relative import (the package uses absolute imports)'
        if _stage(module) != 'nodes':
            ros = [n for n in _imports(path) if n.split('.')[0] in ROS]
            assert not ros, f'{module} (core) imports ROS: {ros}'


def _module_level_imports(tree: ast.Module) -> list:
    """Return the names imported outside every function body (run when the module loads)."""
    out, todo = [], list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.append(node.module)
        todo += list(ast.iter_child_nodes(node))
    return out


def test_the_core_imports_launch_only_inside_functions():
    """launch_chain builds the launch files' include; importing it needs no launch."""
    for path, module in _modules():
        if _stage(module) != 'nodes':
            top = _module_level_imports(ast.parse(path.read_text()))
            launch = [n for n in top if n.split('.')[0] in ('launch', 'launch_ros')]
            assert not launch, f'{module} (core) imports launch as it loads: {launch}'


#: The nodes' shared plumbing: the wire formats and the bridge subpackage (no node there).
SHARED = ('gesture_synth.nodes.messages', 'gesture_synth.nodes.bridge')


def _shared(module: str) -> bool:
    return any(module == s or module.startswith(s + '.') for s in SHARED)


def test_no_node_imports_another_node():
    for path, module in _modules():
        if _stage(module) != 'nodes' or module == 'gesture_synth.nodes':
            continue
        nodes = {n for n in _imports(path) if n.startswith('gesture_synth.nodes.')
                 and _is_module(n) and not _shared(n)}
        assert not nodes, f'{module} imports nodes: {sorted(nodes)}'


def test_every_module_beside_the_shared_ones_is_a_node_of_setup_py():
    """nodes/ holds nodes and the shared plumbing; each node is a console script."""
    setup = (PACKAGE.parent / 'setup.py').read_text()
    for path, module in _modules():
        if _stage(module) != 'nodes' or module == 'gesture_synth.nodes' or _shared(module):
            continue
        assert f"'{module}:main'" in setup, f'{module} is neither shared nor a node of setup.py'


def test_the_readme_names_every_bridge_module():
    """The README's layout row of ``nodes/`` lists each module of the bridge."""
    readme = (PACKAGE.parent / 'README.md').read_text()
    row = next(line for line in readme.splitlines() if line.startswith('| `nodes/`'))
    bridge = {p.stem for p in (PACKAGE / 'nodes' / 'bridge').glob('*.py')} - {'__init__'}
    missing = bridge - set(re.findall(r'`(\w+)`', row))
    assert not missing, f'the README layout row of nodes/ lacks {sorted(missing)}'


def _layout_section() -> str:
    readme = (PACKAGE.parent / 'README.md').read_text()
    return readme[readme.index('## Layout'):readme.index('## Tests and benchmarks')]


SUBPACKAGES = sorted(p.name for p in PACKAGE.iterdir() if (p / '__init__.py').is_file())


@pytest.mark.parametrize('sub', SUBPACKAGES)
def test_the_readme_layout_row_names_every_module_of_its_subpackage(sub):
    """The README's layout table and the tree agree: each module is in its stage's row."""
    row = next(line for line in _layout_section().splitlines()
               if line.startswith(f'| `{sub}/`'))
    modules = {p.stem for p in (PACKAGE / sub).rglob('*.py')} - {'__init__'}
    missing = modules - set(re.findall(r'`(\w+)`', row))
    assert not missing, f'the README layout row of {sub}/ lacks {sorted(missing)}'


def test_the_readme_layout_names_every_top_level_module():
    named = set(re.findall(r'gesture_synth\.(\w+)|`(\w+)`', _layout_section()))
    named = {a or b for a, b in named}
    modules = {p.stem for p in PACKAGE.glob('*.py')} - {'__init__'}
    assert modules <= named, f'the README layout lacks {sorted(modules - named)}'


def test_no_import_cycle_between_modules():
    graph = {}
    for path, module in _modules():
        graph[module] = {n for n in _imports(path)
                         if n.startswith('gesture_synth.') and _is_module(n) and n != module
                         and not module.startswith(n + '.')}
    state = {}

    def visit(m, trail):
        state[m] = 'open'
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 'open':
                raise AssertionError('import cycle: ' + ' -> '.join(trail + [m, n]))
            if n not in state:
                visit(n, trail + [m])
        state[m] = 'done'
    for m in sorted(graph):
        if m not in state:
            visit(m, [])


@pytest.mark.parametrize('path,module', [m for m in _modules() if _stage(m[1]) == 'outputs'],
                         ids=lambda v: str(v))
def test_writers_run_no_part_of_the_pipeline(path, module):
    """Outputs write what they are given; the commands (and ``performance``) compose."""
    for name in _imports(path):
        assert not name.startswith(('gesture_synth.synthesis', 'gesture_synth.synthesizer',
                                    'gesture_synth.model')), f'{module} imports {name}'
