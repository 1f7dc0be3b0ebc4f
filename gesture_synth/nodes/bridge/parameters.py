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

"""Parameter descriptors and the parameters several nodes declare alike.

:func:`describe` (a descriptor with a range), the model, lag and rule parameters of the
decoding nodes, ``end_idle_s``, and the retargeting of the nodes that publish
trajectories (``urdf``, ``retarget_config``).
"""

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)

from gesture_synth.errors import ParameterError


def describe(description: str, *, lo=None, hi=None, step=0.0, read_only=False,
             kind=None) -> ParameterDescriptor:
    """Return a ParameterDescriptor with a description and an optional [lo, hi] range."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    if kind is not None:
        d.type = kind
    if lo is not None and isinstance(lo, int) and isinstance(hi, int):
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=int(step))]
        d.type = ParameterType.PARAMETER_INTEGER
    elif lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=float(step))]
        d.type = ParameterType.PARAMETER_DOUBLE
    return d


#: Live lags the decoding nodes accept [s]; audio_player's lag_s goes from 0 (the say
#: action) to the same top.
LAG_RANGE = (0.2, 10.0)


def declare_rule_parameters(node) -> dict:
    """Declare the rule switches (read-only) on node; return their Synthesizer keywords.

    ``paper`` (the system as printed: w = 1, one unit per phrase, no rules),
    ``rest_in_pauses``, ``align_beats`` (stroke retiming) and ``split_phrases`` (unit
    splitting): a rule's parameter left at '' keeps the default (on, or off with
    ``paper``), true / false (a bool or its string) sets it
    (:func:`~gesture_synth.synthesis.synthesizer.rule_switches`).
    """
    from gesture_synth.synthesis.synthesizer import rule_switches
    node.declare_parameter('paper', False, describe(
        'Run the system as printed in the paper (w = 1, one unit per phrase, no rules); '
        'read-only.', read_only=True))
    rules = {}
    for name, what in RULE_PARAMETERS.items():
        d = describe(f"{what}: true, false or '' (the default: on, off with paper); "
                     'read-only.', read_only=True)
        d.dynamic_typing = True            # -p rest_in_pauses:=false arrives as a bool
        node.declare_parameter(name, '', d)
        rules[name] = _tristate(name, node.get_parameter(name).value)
    return rule_switches(paper=bool(node.get_parameter('paper').value), **rules)


#: The rule switches of :func:`declare_rule_parameters`: parameter -> what it switches.
RULE_PARAMETERS = {'rest_in_pauses': 'Hold the arms still in the pauses of the speech',
                   'align_beats': 'Move the strokes onto the prosodic peaks',
                   'split_phrases': 'Realise a long phrase by several units of its class'}


def _tristate(name: str, value):
    """Return True, False or None (default) for a rule parameter's value (bool or string)."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ('', 'default'):
        return None
    if text in ('true', 'false'):
        return text == 'true'
    raise ParameterError(f"{name}={value!r}: give 'true', 'false' or '' (the default).")


def declare_model_parameters(node) -> tuple:
    """Declare ``model``, ``lag_s``, ``latency_reserve_s`` and the rules (read-only).

    Returns (Synthesizer, lag_s, budget_s): the core gets the budget ``lag_s -
    latency_reserve_s`` (:func:`gesture_synth.synthesis.live.split_lag`), the rest covers chunking,
    transport and processing, so that a trajectory stamped speech time + lag_s arrives
    before it is due.
    """
    from gesture_synth.synthesis.synthesizer import LAG_S, Synthesizer
    node.declare_parameter('model', '', describe(
        "Model file ('' = the shipped model); read-only.", read_only=True))
    node.declare_parameter('lag_s', LAG_S, describe(
        'Live lag [s]: motion plays this long after its speech (prosody_node and '
        'decoder_node must agree: the labels carry it); read-only.', lo=LAG_RANGE[0],
        hi=LAG_RANGE[1], read_only=True))
    node.declare_parameter('latency_reserve_s', 0.15, describe(
        'Part of lag_s kept for chunking, transport and processing [s]; read-only.',
        lo=0.0, hi=5.0, read_only=True))
    lag_s = float(node.get_parameter('lag_s').value)
    reserve = float(node.get_parameter('latency_reserve_s').value)
    if lag_s - reserve < 0.1:
        raise ParameterError(f'latency_reserve_s={reserve:g} leaves less than 0.1 s of '
                             f'lag_s={lag_s:g} to the decoder; lower it or raise lag_s.')
    synth = Synthesizer.load(node.get_parameter('model').value or None, lag_s=lag_s,
                             **declare_rule_parameters(node))
    return synth, lag_s, lag_s - reserve


def declare_context(node) -> float:
    """Declare ``context_s`` (read-only); return the utterance timing's speech context [s].

    Each utterance is planned after that much of the speech said before it
    (:mod:`gesture_synth.synthesis.speech_context`); 0 with ``paper`` (declared before).
    """
    from gesture_synth.synthesis.utterance_defaults import CONTEXT_RANGE_S, CONTEXT_S
    node.declare_parameter('context_s', CONTEXT_S, describe(
        'Utterance timing: plan each utterance after this much of the speech said before it '
        '[s] (0: each on its own, as the paper; 0 too with paper:=true); read-only.',
        lo=CONTEXT_RANGE_S[0], hi=CONTEXT_RANGE_S[1], read_only=True))
    if node.get_parameter('paper').value:
        return 0.0
    return float(node.get_parameter('context_s').value)


def declare_remember_voice(node) -> bool:
    """Declare ``remember_voice`` (read-only); return whether live streams go on with the voice.

    True: each stream starts from what the last one learned of the voice
    (:class:`~gesture_synth.synthesis.live.VoiceMemory`). Off by default: a fresh stream
    forgets whatever came before it, a stream of noise or of a hostile sender included
    (``test_ros_fuzz``); off too with ``paper`` (declared before).
    """
    node.declare_parameter('remember_voice', False, describe(
        'Live timing: start each stream from what the last one learned of the voice (its '
        'prosody normalisation and level reference) instead of the training speech; '
        'read-only.', read_only=True))
    return bool(node.get_parameter('remember_voice').value) and \
        not node.get_parameter('paper').value


def declare_niceness(node) -> int:
    """Declare ``niceness`` (read-only): what the node's process lowers its threads to.

    The live chain's nodes declare it; :func:`gesture_synth.nodes.bridge.runner.run` applies
    it once the node is built (after the model's load and warm-up), and only when the node
    is its own process: a node built inside another program leaves that program's niceness
    alone (:mod:`gesture_synth.nodes.bridge.cpu_priority`).
    """
    from gesture_synth.nodes.bridge.cpu_priority import DEFAULT_NICENESS, NICENESS_RANGE
    node.declare_parameter('niceness', DEFAULT_NICENESS, describe(
        'Niceness the node lowers its threads to when it starts, above other work (never '
        'raised; 0: not above it); needs root, CAP_SYS_NICE or a nice limit, else a '
        'warning; read-only.', lo=NICENESS_RANGE[0], hi=NICENESS_RANGE[1], read_only=True))
    return int(node.get_parameter('niceness').value)


def declare_end_idle(node, default_s: float, lag_s: float, what: str) -> float:
    """Declare ``end_idle_s`` (read-only): silence of the input that ends the stream [s].

    It must stay under ``lag_s``: the held-back tail is flushed when it elapses and its
    motion is due ``lag_s`` after its speech.
    """
    node.declare_parameter('end_idle_s', default_s, describe(
        f'No {what} for this long [s] of wall time ends the stream (its held-back tail is '
        'published); under lag_s; read-only.', lo=0.02, hi=LAG_RANGE[1], read_only=True))
    idle = float(node.get_parameter('end_idle_s').value)
    if idle >= lag_s:
        raise ParameterError(f'end_idle_s={idle:g} must be under lag_s={lag_s:g}: the tail of '
                             'an utterance would be flushed after its motion was due.')
    return idle


def declare_retargeting(node):
    """Declare ``urdf`` and ``retarget_config`` (read-only); return the Retargeter they name.

    '' for either: the shipped avatar or its retargeting
    (:func:`gesture_synth.robot.retarget.avatar_retargeter`, the one home of those defaults).
    """
    from gesture_synth.robot.retarget import avatar_retargeter
    node.declare_parameter('urdf', '', describe(
        "URDF to retarget to ('' = urdf/avatar.urdf); read-only.", read_only=True))
    node.declare_parameter('retarget_config', '', describe(
        "Retargeting YAML ('' = config/retarget.yaml); read-only.", read_only=True))
    retarget, _ = avatar_retargeter(node.get_parameter('urdf').value or None,
                                    node.get_parameter('retarget_config').value or None)
    return retarget
