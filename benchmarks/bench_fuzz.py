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

"""Benchmark: a long seeded fuzz of the subscriber nodes, and how fast every node stops.

decoder_node, prosody_node, player_node and dynamixel_arms (over the Protocol 2.0 emulator
on a pty) run as processes of their own (real rclpy, real DDS), each in its own namespace;
this process sends them, in turn, the adversarial messages of ``test/fuzz_messages.py``
(the generator the CI fuzz uses), then one valid stream each. Printed per node: messages
sent; crashes (the process died: it is started again and the fuzz goes on); hangs (no
answer to the valid stream within 60 s); peak RSS (VmHWM of /proc/<pid>/status);
joint_states steps over the URDF velocity limit x tick (player_node, every tick heard) and
servo goal steps over max_velocity x command period (dynamixel_arms, every goal the
emulator received); then the time from SIGINT/SIGTERM to exit of the fuzzed processes.

Second table: every node started and stopped ``rounds`` times (SIGINT and SIGTERM in turn,
all nodes at once): exit codes, median, p95 and max stop latency. The claim is "within a
second, every time"; the tests only check that they stop (exit 0), never how fast.

Usage: ``python benchmarks/bench_fuzz.py [--quick]`` (quick: 100 messages a node and 2 stop
rounds, the CI smoke run; full: 25,000 a node, 100,000 in all, and 20 stop rounds).
"""

import argparse
import contextlib
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from typing import Callable, Dict, List, Optional

import numpy as np

from ros_graph import spawn, spinning, wait

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the shared fuzz generator
URDF = REPO / 'urdf' / 'avatar.urdf'
DXL_YAML = REPO / 'config' / 'dynamixel.yaml'
NAMESPACE = f'/fuzz_{os.getpid()}'
RATE_HZ = 50.0
#: Liveness bound: no answer to a valid stream for this long is a hang [s].
HANG_S = 60.0
SEED = 20161011
#: Messages between two looks at the processes (died? memory?).
CHECK_EVERY = 500
#: What each node logs once it is spinning (as test/test_ros_stop.py waits for).
MARKERS = {'player_node': 'publishing', 'decoder_node': 'decoder: lag',
           'prosody_node': 'prosody: label lag', 'pipeline_node': 'gesture_pipeline:',
           'dynamixel_node': 'unconfigured'}


def peak_rss_mb(pid: int) -> float:
    """Return the peak resident set (VmHWM) of process pid [MB], or NaN if it is gone."""
    with contextlib.suppress(OSError):
        for line in pathlib.Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


class Target:
    """One fuzzed node process: its topics, its junk, and what happened to it."""

    def __init__(self, module: str, params: dict, topics: dict, fuzz: Callable, logdir):
        self.module, self.params, self.topics, self.fuzz = module, params, topics, fuzz
        self.ns = f'{NAMESPACE}/{module}'
        self.log = logdir / f'{module}.log'
        self.proc, self.pubs = None, {}
        self.sent = self.crashes = self.hangs = 0
        self.rss_mb, self.stop_s, self.exit_code = 0.0, float('nan'), None
        self.ready: Callable[[], bool] = lambda: all(
            p.get_subscription_count() for p in self.pubs.values())

    def start(self, domain: int) -> None:
        """Start the process (again, after a crash) and wait until it hears every topic."""
        offset = self.log.stat().st_size if self.log.exists() else 0
        with open(self.log, 'a') as log:
            self.proc = spawn(self.module, self.params, self.ns, domain, log)
        if not wait(lambda: MARKERS[self.module] in self.log.read_text()[offset:], HANG_S):
            raise RuntimeError(f'{self.module} did not start; see {self.log}')

    def look(self) -> bool:
        """Note the peak memory; return False (and count a crash) if the process died."""
        self.rss_mb = np.nanmax([self.rss_mb, peak_rss_mb(self.proc.pid)])
        if self.proc.poll() is None:
            return True
        self.crashes += 1
        return False

    def send(self, rng: np.random.Generator) -> None:
        """Publish one adversarial message."""
        topic, msg = self.fuzz(rng)
        self.pubs[topic].publish(msg)
        self.sent += 1

    def stop(self, sig: signal.Signals) -> None:
        """Signal the process; note how long it took to exit and its exit code."""
        self.look()
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            self.exit_code = self.proc.wait(timeout=HANG_S)
        except subprocess.TimeoutExpired:      # a hang: kill it, report 'killed'
            self.proc.kill()
            self.proc.wait()
            self.exit_code = 'killed'
        self.stop_s = time.monotonic() - t0


# -- the graph under fuzz ----------------------------------------------------------------------
class Rig:
    """The four fuzzed node processes, the emulator, and a probe publishing to them."""

    def __init__(self, ctx, emu, logdir: pathlib.Path, domain: int):
        import rclpy
        import fuzz_messages as fz
        from gesture_synth.robot.dynamixel.config import load_config
        from gesture_synth.robot.kinematics import joint_limits
        from gesture_synth.synthesis.synthesizer import Synthesizer
        self.ctx, self.emu, self.domain = ctx, emu, domain
        self.probe = rclpy.create_node('fuzz_probe', context=ctx)
        self.clock = self.probe.get_clock()
        self.limits = joint_limits(URDF)
        self.dxl = load_config(DXL_YAML)
        self.n_labels = n_labels = int(Synthesizer.load(None).model.hsmm.n_labels)
        msgs = _audio_msgs()
        names, servo_names = list(self.limits), list(self.dxl.names)
        self.seen = {'states': [], 'trajs': [], 'labels': []}
        self.targets = {
            'decoder_node': Target('decoder_node', {'warn_period_s': 0.0}, {
                'prosody_labels': 'labels', 'rhythm_envelope': 'envelope'},
                lambda rng: fz.decoder_fuzz(rng, n_labels), logdir),
            'prosody_node': Target('prosody_node', {'warn_period_s': 0.0}, {
                'audio': 'audio', 'audio_info': 'info'},
                lambda rng: fz.prosody_fuzz(rng, msgs), logdir),
            'player_node': Target('player_node', {
                'urdf': URDF, 'publish_rate_hz': RATE_HZ, 'warn_period_s': 0.0}, {
                'gesture_trajectory': 'trajectory'},
                lambda rng: fz.player_fuzz(rng, names, self.now), logdir),
            'dynamixel_node': Target('dynamixel_node', {
                'port': emu.device, 'latency_timer_ms': 100.0, 'watchdog_s': 30.0,
                'urdf': URDF}, {'joint_states': 'command'},
                lambda rng: fz.dynamixel_fuzz(rng, servo_names), logdir)}
        self._publishers(msgs)
        self._subscriptions()

    def now(self) -> float:
        """Return the ROS clock of the nodes (system time) [s]."""
        return self.clock.now().nanoseconds * 1e-9

    def _publishers(self, msgs) -> None:
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, Int32MultiArray
        from trajectory_msgs.msg import JointTrajectory
        from gesture_synth.nodes.bridge.qos import AUDIO_SUB_QOS, PROSODY_QOS
        from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, LATCHED_QOS, TRAJECTORY_QOS
        types = {'prosody_labels': (Int32MultiArray, PROSODY_QOS),
                 'rhythm_envelope': (Float64MultiArray, PROSODY_QOS),
                 'audio': (msgs.AudioDataStamped, AUDIO_SUB_QOS),
                 'audio_info': (msgs.AudioInfo, LATCHED_QOS),
                 'gesture_trajectory': (JointTrajectory, TRAJECTORY_QOS),
                 'joint_states': (JointState, JOINT_STATE_QOS)}
        for t in self.targets.values():
            for topic in t.topics:
                msg_type, qos = types[topic]
                t.pubs[topic] = self.probe.create_publisher(msg_type, f'{t.ns}/{topic}', qos)

    def _subscriptions(self) -> None:
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Int32MultiArray
        from trajectory_msgs.msg import JointTrajectory
        from gesture_synth.nodes.prosody_node import PROSODY_QOS
        from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, TRAJECTORY_QOS
        seen, ns = self.seen, {k: t.ns for k, t in self.targets.items()}

        def state(m):
            seen['states'].append((m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec,
                                   tuple(m.name), np.array(m.position)))
        heard_all = QoSProfile(depth=1000, reliability=JOINT_STATE_QOS.reliability,
                               history=JOINT_STATE_QOS.history)   # a slow probe drops less
        self.probe.create_subscription(JointState, f'{ns["player_node"]}/joint_states', state,
                                       heard_all)
        self.probe.create_subscription(
            JointTrajectory, f'{ns["decoder_node"]}/gesture_trajectory', lambda m: seen[
                'trajs'].append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
            TRAJECTORY_QOS)
        self.probe.create_subscription(
            Int32MultiArray, f'{ns["prosody_node"]}/prosody_labels',
            lambda m: seen['labels'].append(tuple(m.data[:3])), PROSODY_QOS)

    # -- bringing the processes up ---------------------------------------------------------
    def start(self, target: Target) -> None:
        """Start a node process, drive dynamixel_arms to active, wait until it hears us."""
        target.start(self.domain)
        if target.module == 'dynamixel_node':
            for transition in (1, 3):           # lifecycle_msgs Transition: configure, activate
                self._transition(target, transition)
        if not wait(target.ready, HANG_S):
            raise RuntimeError(f'{target.module} never subscribed; see {target.log}')

    def _transition(self, target: Target, transition_id: int) -> None:
        from lifecycle_msgs.srv import ChangeState
        client = self.probe.create_client(ChangeState, f'{target.ns}/dynamixel_arms/'
                                                       'change_state')
        try:
            if not client.wait_for_service(timeout_sec=HANG_S):
                raise RuntimeError(f'no lifecycle service; see {target.log}')
            req = ChangeState.Request()
            req.transition.id = transition_id
            future = client.call_async(req)
            if not wait(future.done, HANG_S) or not future.result().success:
                raise RuntimeError(f'lifecycle transition {transition_id} failed; see '
                                   f'{target.log}')
        finally:
            self.probe.destroy_client(client)


def _audio_msgs():
    """Return audio_common_msgs.msg (built by scripts/setup_ros.sh)."""
    import audio_common_msgs.msg
    return audio_common_msgs.msg


# -- a valid stream after the fuzz: does each node still answer? -------------------------------
def answers_decoder(rig: Rig, rng: np.random.Generator) -> bool:
    """Send 6 s of valid labels and envelope: a trajectory of that stream must come."""
    from gesture_synth.nodes.messages import envelope_to_msg, labels_to_msg
    pubs, start = rig.targets['decoder_node'].pubs, 7000.0 + rng.integers(1000)
    labels = rng.integers(0, rig.n_labels, size=240)
    pubs['rhythm_envelope'].publish(envelope_to_msg(0, 80.0, start,
                                                    np.abs(rng.normal(0, 1, 480))))
    time.sleep(0.1)
    for first in range(0, len(labels), 5):
        pubs['prosody_labels'].publish(labels_to_msg(first, start, labels[first:first + 5]))
        time.sleep(0.002)
    pubs['prosody_labels'].publish(labels_to_msg(len(labels), start, []))
    return wait(lambda: any(s >= start for s in rig.seen['trajs']), HANG_S)


def answers_prosody(rig: Rig, rng: np.random.Generator) -> bool:
    """Send 3 s of 16 kHz audio, then a jump that ends the stream: its labels must come."""
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    msgs, pubs = _audio_msgs(), rig.targets['prosody_node'].pubs
    pubs['audio_info'].publish(msgs.AudioInfo(sample_rate=16000, channels=1,
                                              sample_format='S16LE', coding_format='wave'))
    time.sleep(0.5)
    start = 9000 + int(rng.integers(1000))
    y = (3000 * np.sin(np.arange(48_000) * 0.05) * rng.random(48_000)).astype('<i2')
    for i in list(range(0, len(y), 320)) + [10 ** 6]:
        m = msgs.AudioDataStamped()
        m.header.stamp = to_time_msg(start + i / 16000)
        m.audio.data = y[i % len(y):i % len(y) + 320].tobytes()
        pubs['audio'].publish(m)
        time.sleep(0.003)
    return wait(lambda: any(lab[1] == start for lab in rig.seen['labels']), HANG_S)


def answers_player(rig: Rig, rng: np.random.Generator) -> bool:
    """Send 5 s at 70 % of the widest joint's range: joint_states must get there."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from gesture_synth.nodes.bridge.conversions import to_duration_msg, to_time_msg
    names = list(rig.limits)
    j = int(np.argmax([hi - lo for lo, hi, _ in rig.limits.values()]))
    lo, hi, _ = rig.limits[names[j]]
    goal = lo + 0.7 * (hi - lo)
    msg = JointTrajectory(joint_names=[names[j]])
    msg.header.stamp = to_time_msg(rig.now() + 0.3)
    msg.points = [JointTrajectoryPoint(positions=[goal], time_from_start=to_duration_msg(
        0.025 * k)) for k in range(200)]
    n = len(rig.seen['states'])
    rig.targets['player_node'].pubs['gesture_trajectory'].publish(msg)
    return wait(lambda: any(abs(s[2][j] - goal) < 1e-6 for s in rig.seen['states'][n:]
                            if len(s[2]) > j), HANG_S)


def answers_dynamixel(rig: Rig, rng: np.random.Generator) -> bool:
    """Send a valid command: the emulator's elbow goal must get there."""
    from sensor_msgs.msg import JointState
    from gesture_synth.robot.dynamixel.driver import rad_to_tick
    elbow = rig.dxl.joint('left_elbow')
    goal = {'left_elbow': 1.2, 'right_shoulder_roll': 0.8}
    pub = rig.targets['dynamixel_node'].pubs['joint_states']

    def reached():
        pub.publish(JointState(name=list(goal), position=list(goal.values())))
        return rig.emu.read_field(elbow.dxl_id, 'goal_position') == rad_to_tick(elbow, 1.2)
    return wait(reached, HANG_S)


ANSWERS = {'decoder_node': answers_decoder, 'prosody_node': answers_prosody,
           'player_node': answers_player, 'dynamixel_node': answers_dynamixel}


# -- the fuzz ------------------------------------------------------------------------------
def fuzz(rig: Rig, per_node: int, rng: np.random.Generator) -> None:
    """Send per_node adversarial messages to every node, in turn; restart what dies."""
    targets = list(rig.targets.values())
    for k in range(per_node):
        for t in targets:
            t.send(rng)
        if k % 50 == 49:
            time.sleep(0.05)              # let the queues drain now and then
        if k % CHECK_EVERY == CHECK_EVERY - 1:
            _look(rig)
    time.sleep(1.0)
    _look(rig)


def _look(rig: Rig) -> None:
    """Restart every node process that died (a crash, counted)."""
    for t in rig.targets.values():
        if not t.look():
            print(f'{t.module} died (exit {t.proc.returncode}); see {t.log}', file=sys.stderr)
            rig.start(t)


def check_answers(rig: Rig, rng: np.random.Generator) -> None:
    """Send each node a valid stream; no answer from a living process is a hang."""
    for name, answers in ANSWERS.items():
        t = rig.targets[name]
        if not answers(rig, rng):
            if t.look():
                t.hangs += 1
            else:
                rig.start(t)


def joint_state_steps(rig: Rig) -> dict:
    """Count joint_states ticks stepping over the URDF velocity x tick, or out of limits.

    A tick's allowance is vmax x min(stamp gap, 1 / rate) (a late tick may not catch up),
    as in test/test_ros_player.py, for two ticks heard one period apart. Under load the probe
    does not hear every tick (a reliable KEEP_LAST queue overwrites): between two heard
    ticks k periods apart the arm may have moved k allowances, which is counted apart
    ('across unheard ticks', the bound vmax x stamp gap) since from outside it cannot be
    told from a late tick that caught up. Stamps that do not increase are counted apart.
    """
    names = tuple(rig.limits)
    states = [s for s in rig.seen['states'] if s[1] == names]
    ns = np.array([s[0] for s in states], dtype=np.int64)
    pos = np.array([s[2] for s in states]).reshape(len(states), len(names))
    lo, hi, vmax = (np.array([rig.limits[n][i] for n in names]) for i in range(3))
    gap = np.diff(ns)[:, None] * 1e-9
    step = np.abs(np.diff(pos, axis=0))
    consecutive = gap[:, 0] <= 1.5 / RATE_HZ
    dt = np.minimum(gap, 1.0 / RATE_HZ)
    ratio = step / (vmax * np.maximum(dt, 1e-9) + 1e-12)
    over = (step > vmax * (dt + 2e-9) + 1e-12).any(axis=1)
    across = (step > vmax * (gap + 2e-9) + 1e-12).any(axis=1)
    return {'ticks': len(states), 'over': int(np.sum(over & consecutive)),
            'max_ratio': float(ratio[consecutive].max()) if consecutive.any() else 0.0,
            'gaps': int(np.sum(~consecutive)), 'over_gaps': int(np.sum(across & ~consecutive)),
            'repeated': int(np.sum(np.diff(ns) <= 0)),
            'out': int(np.sum((pos < lo - 1e-9) | (pos > hi + 1e-9)))}


def servo_goal_steps(rig: Rig) -> dict:
    """Count servo goals stepping over max_velocity x command period (or out of limits)."""
    from gesture_synth.robot.dynamixel.driver import rad_to_tick
    goals = over = out = 0
    worst = 0.0
    for j in rig.dxl.joints:
        log = np.array(rig.emu.servos[j.dxl_id].goal_log, dtype=float)
        lo, hi = sorted((rad_to_tick(j, j.lower), rad_to_tick(j, j.upper)))
        allowed = j.max_velocity * rig.dxl.command_period_s + 1.5 / j.info.ticks_per_rad
        steps = np.abs(np.diff(log)) / j.info.ticks_per_rad
        goals, over = goals + len(log), over + int(np.sum(steps > allowed))
        out += int(np.sum((log < lo) | (log > hi)))
        worst = max(worst, float(steps.max() / allowed) if len(steps) else 0.0)
    return {'goals': goals, 'over': over, 'max_ratio': worst, 'out': out}


# -- stop latency ----------------------------------------------------------------------------
STOP_PARAMS = {'dynamixel_node': {'port': '/dev/null'}}


def stop_round(k: int, domain: int, logdir: pathlib.Path) -> Dict[str, tuple]:
    """Start every node at once, then signal them all (SIGINT, SIGTERM in turn).

    Returns {module: (seconds from the signal to exit, exit code)}.
    """
    procs, logs = {}, {}
    for m in MARKERS:
        logs[m] = logdir / f'stop_{m}_{k}.log'
        with open(logs[m], 'w') as log:
            procs[m] = spawn(m, STOP_PARAMS.get(m, {}), f'{NAMESPACE}/stop_{k}', domain, log)
    for m, path in logs.items():
        if not wait(lambda: MARKERS[m] in path.read_text() or procs[m].poll() is not None,
                    HANG_S):
            raise RuntimeError(f'{m} did not start; see {path}')
    time.sleep(0.05 * (k % 5))                  # stop them at different moments
    sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
    t0 = time.monotonic()
    for p in procs.values():
        p.send_signal(sig)
    return _exits(procs, t0)


def _exits(procs: dict, t0: float) -> Dict[str, tuple]:
    """Poll every process until all exit (kill the rest after HANG_S).

    Returns {module: (seconds from t0 to its exit, exit code or 'killed')}.
    """
    out = {}
    while len(out) < len(procs) and time.monotonic() - t0 < HANG_S:
        for m, p in procs.items():
            if m not in out and p.poll() is not None:
                out[m] = (time.monotonic() - t0, p.returncode)
        time.sleep(0.002)
    for m, p in procs.items():
        if m not in out:
            p.kill()
            p.wait()
            out[m] = (time.monotonic() - t0, 'killed')
    return out


def stop_table(rounds: int, domain: int, logdir: pathlib.Path) -> List[str]:
    """Return the Markdown table of the stop latencies over rounds starts of every node."""
    runs = [stop_round(k, domain, logdir) for k in range(rounds)]
    lines = [f'Stop latency, {rounds} starts of every node, all five signalled at once '
             '(SIGINT and SIGTERM in turn):', '',
             '| node | stops | exit 0 | median [ms] | p95 [ms] | max [ms] |',
             '| --- | --- | --- | --- | --- | --- |']
    for m in MARKERS:
        s = np.array([r[m][0] for r in runs])
        ok = sum(r[m][1] == 0 for r in runs)
        lines.append(f'| {m} | {len(s)} | {ok} | {1e3 * np.median(s):.0f} | '
                     f'{1e3 * np.percentile(s, 95):.0f} | {1e3 * s.max():.0f} |')
    return lines


# -- the tables ------------------------------------------------------------------------------
def fuzz_table(rig: Rig, seconds: float) -> List[str]:
    """Return the Markdown table of the fuzz: per node, what was sent and what broke."""
    js, servo = joint_state_steps(rig), servo_goal_steps(rig)
    limit = {'player_node': f'{js["over"]} of {js["ticks"]} ticks (max {js["max_ratio"]:.2f}'
                            f'x; {js["out"]} out of range, {js["repeated"]} stamps repeated; '
                            f'{js["over_gaps"]} of {js["gaps"]} steps across unheard ticks '
                            'over vmax x gap)',
             'dynamixel_node': f'{servo["over"]} of {servo["goals"]} goals (max '
                               f'{servo["max_ratio"]:.2f}x; {servo["out"]} out of range)'}
    total = sum(t.sent for t in rig.targets.values())
    lines = [f'{total} adversarial messages in {seconds:.0f} s (seed {SEED}), load average '
             f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.', '',
             '| node | messages | crashes | hangs | peak RSS [MB] | steps over the velocity '
             'limit | stop after the fuzz [ms] (exit) |',
             '| --- | --- | --- | --- | --- | --- | --- |']
    for name, t in rig.targets.items():
        lines.append(f'| {name} | {t.sent} | {t.crashes} | {t.hangs} | {t.rss_mb:.0f} | '
                     f'{limit.get(name, "-")} | {1e3 * t.stop_s:.0f} ({t.exit_code}) |')
    return lines


def run_fuzz(per_node: int, domain: int, logdir: pathlib.Path) -> List[str]:
    """Bring up the rig, fuzz it, check the answers, stop it; return the fuzz table."""
    import rclpy
    from rclpy.context import Context
    from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
    from gesture_synth.robot.dynamixel.config import load_config
    rng = np.random.default_rng(SEED)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    emu = Emulator(servos_from_config(load_config(DXL_YAML)), time_scale=20.0)
    emu.start()
    rig = None
    try:
        rig = Rig(ctx, emu, logdir, domain)
        with spinning(ctx, rig.probe):
            for t in rig.targets.values():
                rig.start(t)
            t0 = time.monotonic()
            fuzz(rig, per_node, rng)
            check_answers(rig, rng)
            seconds = time.monotonic() - t0
            for k, t in enumerate(rig.targets.values()):
                t.stop(signal.SIGINT if k % 2 == 0 else signal.SIGTERM)
        return fuzz_table(rig, seconds)
    finally:
        for t in (rig.targets.values() if rig else []):
            if t.proc is not None and t.proc.poll() is None:
                t.proc.kill()
        emu.stop()
        rclpy.shutdown(context=ctx)


def run(quick: bool) -> str:
    """Return the fuzz table and the stop-latency table."""
    domain = 201 + os.getpid() % 30
    with tempfile.TemporaryDirectory() as tmp:
        logdir = pathlib.Path(os.environ.get('BENCH_FUZZ_LOGS', tmp))
        logdir.mkdir(parents=True, exist_ok=True)
        lines = run_fuzz(100 if quick else 25_000, domain, logdir)
        lines += [''] + stop_table(2 if quick else 20, domain, logdir)
    return '\n'.join(lines)


def main(argv: Optional[list] = None) -> int:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='100 messages a node, 2 stop rounds (CI smoke run)')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
