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

"""The README's QoS table is the QoS the nodes use: the table parsed, the nodes really built.

Each node of setup.py is constructed with the real rclpy (dynamixel_arms configured over the
emulator); the QoS profile of every publisher and subscription it creates is recorded as it
is created (rclpy keeps no profile on the endpoint, and DDS discovery, which ``ros2 topic
info -v`` reads, carries no depth), and reliability and durability are checked once more on
the graph, as ``ros2 topic info -v`` shows them. Action servers are left out (their
endpoints are the action's defaults), and so are every node's ``/parameter_events`` and
``/rosout``.

A QoS cell holds one ``<reliable|best effort>, <volatile|transient-local>, depth N`` per
topic of its row, in the topic cell's order, separated by ``;`` (one for all of them if
they share it); text in parentheses is a comment.
"""

import ast
import pathlib
import re

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from rosutil import require_audio_msgs, ros_context, Spinner

pytestmark = pytest.mark.ros
REPO = pathlib.Path(__file__).resolve().parents[1]
HEADER = '| node | topic | type | QoS | meaning |'
SPEC = re.compile(r'(reliable|best effort), (volatile|transient-local), depth (\d+)')
#: Topics of every rclpy node, not of this package.
ROS_OWN = frozenset({'/parameter_events', '/rosout'})
RELIABILITY = {ReliabilityPolicy.RELIABLE: 'reliable', ReliabilityPolicy.BEST_EFFORT:
               'best effort'}
DURABILITY = {DurabilityPolicy.VOLATILE: 'volatile',
              DurabilityPolicy.TRANSIENT_LOCAL: 'transient-local'}


def _comment_free(text: str) -> str:
    return re.sub(r'\([^)]*\)', '', text).strip()


def readme_qos() -> dict:
    """Return ``{node: {(topic, 'pub' | 'sub'): (reliability, durability, depth)}}``."""
    lines = (REPO / 'README.md').read_text().splitlines()
    assert HEADER in lines, f'README.md has no table headed {HEADER}'
    out = {}
    for line in lines[lines.index(HEADER) + 2:]:
        if not line.startswith('|'):
            break
        node_cell, topic_cell, _, qos_cell, _ = [c.strip() for c in line.strip('|').split(' | ')]
        topics = []
        for part in topic_cell.split('→'):
            kind = re.search(r'\((pub|sub|action server)\)', part)
            assert kind, f'README QoS row {line[:60]!r}: no (pub) or (sub) in {part!r}'
            if kind.group(1) != 'action server':
                topics += [(t, kind.group(1)) for t in re.findall(r'`([^`]+)`', part)]
        specs = [_comment_free(s) for s in qos_cell.split(';')] if topics else []
        specs = specs * len(topics) if len(specs) == 1 else specs
        assert len(specs) == len(topics), f'README QoS row {line[:60]!r}: {len(specs)} QoS ' \
                                          f'for {len(topics)} topics'
        for node in _comment_free(node_cell).split(','):
            rows = out.setdefault(node.strip(), {})
            for topic, spec in zip(topics, specs):
                m = SPEC.fullmatch(spec)
                assert m, f'README QoS row {line[:60]!r}: {spec!r} is not "<reliable|best ' \
                          'effort>, <volatile|transient-local>, depth N"'
                rows[topic] = (m[1], m[2], int(m[3]))
    return out


def _setup_nodes() -> dict:
    tree = ast.parse((REPO / 'setup.py').read_text())
    return next(ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                and any(getattr(t, 'id', '') == 'NODES' for t in n.targets))


NODES = _setup_nodes()


def _profile(qos) -> tuple:
    qos = QoSProfile(depth=qos) if isinstance(qos, int) else qos
    return RELIABILITY[qos.reliability], DURABILITY[qos.durability], qos.depth


def _record_endpoints(monkeypatch) -> dict:
    """Record ``{(node, topic, 'pub' | 'sub'): profile}`` of every endpoint created.

    The real ``create_publisher`` and ``create_subscription`` run; this only notes their
    QoS argument.
    """
    from rclpy.node import Node
    seen = {}
    real = {'pub': Node.create_publisher, 'sub': Node.create_subscription}

    def noting(kind):
        def create(self, msg_type, topic, *args, **kwargs):
            qos = args[1] if kind == 'sub' else args[0]
            seen[(self.get_name(), topic, kind)] = _profile(qos)
            return real[kind](self, msg_type, topic, *args, **kwargs)
        return create
    monkeypatch.setattr(Node, 'create_publisher', noting('pub'))
    monkeypatch.setattr(Node, 'create_subscription', noting('sub'))
    return seen


def _on_graph(node, topic: str, kind: str) -> list:
    """Return [(reliability, durability)] of the node's endpoints of a topic on the graph."""
    info = (node.get_publishers_info_by_topic if kind == 'pub' else
            node.get_subscriptions_info_by_topic)(node.resolve_topic_name(topic))
    return [(RELIABILITY[i.qos_profile.reliability], DURABILITY[i.qos_profile.durability])
            for i in info if i.node_name == node.get_name()]


def _node_class(name: str):
    import importlib
    from rclpy.node import Node
    module = importlib.import_module(NODES[name].split(':')[0])
    (cls,) = [c for c in vars(module).values() if isinstance(c, type) and issubclass(c, Node)
              and c.__module__ == module.__name__]
    return cls


def _build(name: str, ctx, emu):
    """Construct node ``name`` as it runs (dynamixel_arms: configured, its topics exist)."""
    from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
    overrides = {'audio_source': {'file': str(REPO / 'examples' / 'hello.wav')},
                 # no wait for the chain: the say topics it offers once the chain is up
                 'speech_gestures': {'wait_timeout_s': 0.0},
                 'dynamixel_arms': {'port': emu.device if emu else '',
                                    'latency_timer_ms': 100.0}}.get(name, {})
    node = _node_class(name)(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    if isinstance(node, LifecycleNode):
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    return node


@pytest.mark.parametrize('name', sorted(NODES))
def test_the_readme_qos_table_is_the_qos_of_the_node(name, monkeypatch):
    require_audio_msgs()
    from gesture_synth.robot.dynamixel.config import load_config
    from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
    documented = readme_qos()
    assert name in documented, f'the README QoS table has no row for {name}'
    seen = _record_endpoints(monkeypatch)
    emu = (Emulator(servos_from_config(load_config(REPO / 'config' / 'dynamixel.yaml')))
           if name == 'dynamixel_arms' else None)
    try:
        with ros_context() as ctx:
            try:
                node = _build(name, ctx, emu.__enter__() if emu else None)
            except ValueError as exc:
                if name == 'mic_source' and 'no audio input device' in str(exc):
                    pytest.skip(f'no audio input device here: {exc}')
                raise

            def used() -> dict:
                return {(t, k): q for (n, t, k), q in seen.items()
                        if n == node.get_name() and t not in ROS_OWN}
            with Spinner(ctx, node) as spin:
                # a node may offer some topics once it spins (speech_gestures: ChainGate)
                spin.wait_for(lambda: used().keys() >= documented[name].keys(), 30.0)
                used = used()
                assert used == documented[name]
                # what `ros2 topic info -v` shows (discovery: no depth) agrees
                for (topic, kind), (reliability, durability, _) in used.items():
                    assert spin.wait_for(lambda: _on_graph(node, topic, kind) == [
                        (reliability, durability)], 60.0), (topic, kind)
    finally:
        if emu:
            emu.__exit__(None, None, None)
