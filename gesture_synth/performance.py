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

"""A performance: a speech file's motion, retargeted onto the avatar, ready to be written.

The composition behind ``gesture-synth synthesize``, ``render`` and ``export-bag``: the
synthesis (:meth:`Synthesizer.plan_file`, read block by block) or the paper's baseline
(§6.1), the real motion beside them for the A/B setup of §6.5, and the retargeting onto the
avatar's URDF joints. The writers in :mod:`gesture_synth.outputs` take what this gives and
run no part of the pipeline themselves. The robot and video imports wait for the commands
that need them, so ``synthesize`` starts without them.
"""

import numpy as np

from gesture_synth.audio import io as audio_io
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.outputs.files import SynthesisResult
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_S, WORKING_SR


def synthesize_file(audio_path, *, model_path=None, alpha=None, beta=None,
                    baseline: bool = False, seed: int = 0,
                    synth_kwargs: dict = None) -> SynthesisResult:
    """Load speech and a model, and synthesize the arm motion of the whole utterance.

    ``synth_kwargs``: further :class:`Synthesizer` keywords (the rule switches).
    """
    blocks = audio_io.audio_blocks(audio_path)      # the file is checked before the model is read
    kwargs = dict(synth_kwargs or {})
    kwargs.update({k: v for k, v in (('alpha', alpha), ('beta', beta)) if v is not None})
    synth = Synthesizer.load(model_path, **kwargs)
    if baseline:
        check = audio_io.SpeechCheck(WORKING_SR)
        for block in blocks:
            check.push(block)
        check.finish()
        audio_s = check.n_samples / WORKING_SR
        traj, phrases = baseline_trajectory(synth.model.pool, audio_s, fps=synth.fps,
                                            rng=np.random.default_rng(seed),
                                            builder=synth.new_builder())
        segments = [(c, int(round(a / HOP_S)), int(round(d / HOP_S))) for c, a, d in phrases]
    else:
        plan = synth.plan_stream(blocks)   # block by block: a 2 h file is never held whole
        traj, segments, audio_s = plan.trajectory, plan.segments, plan.audio_s
    return SynthesisResult(traj, segments, synth.fps, audio_s, synth)


#: Frames of one hand-clearance check (forward kinematics of every link) at a time.
CLEARANCE_FRAMES = 4096


def baseline_motion(synth: Synthesizer, duration_s: float, seed: int) -> Trajectory:
    """Return the paper's baseline (§6.1) for a Synthesizer's pool, as a Trajectory."""
    out = baseline_trajectory(synth.model.pool, duration_s, fps=synth.fps,
                              rng=np.random.default_rng(seed), builder=synth.new_builder())
    return out[0] if isinstance(out, tuple) else out  # (trajectory, phrases) or trajectory


def windowed_clearance(retargeter, frames: int = CLEARANCE_FRAMES):
    """Return retargeter, its ``hand_clearance`` computed CLEARANCE_FRAMES frames at a time.

    The clearance is per frame (each frame's forward kinematics), so the values are the
    same; but ``apply``'s box avoidance asks it for every frame at once, and the poses of
    every link of 2 h at 30 fps alone took ~0.9 GB.
    """
    whole = type(retargeter).hand_clearance.__get__(retargeter)

    def hand_clearance(q):
        if len(q) <= frames:
            return whole(q)
        return np.concatenate([whole(q[lo:lo + frames]) for lo in range(0, len(q), frames)])
    retargeter.hand_clearance = hand_clearance
    return retargeter


def performance_tracks(audio, *, model=None, urdf=None, retarget=None, compare=None,
                       seed: int = 0) -> tuple:
    """Synthesize the tracks to show for a speech file.

    Parameters
    ----------
    audio : path
        The speech file.
    model, urdf, retarget : path, optional
        Model file, avatar URDF, retargeting YAML (default: the shipped ones).
    compare : path, optional
        A real motion BVH: also show it and the baseline (seeded with ``seed``), §6.5.

    Returns
    -------
    tracks : list of (str, Trajectory)
        In URDF joints: the HSMM synthesis, or real / HSMM / baseline with ``compare``.
    audio : FileSpeech
        The speech file, read block by block (``render_video`` and ``render_still`` take
        it as their audio): never held whole.
    plan : synthesizer.Plan
    class_names : list of str
    urdf : pathlib.Path
    """
    from gesture_synth.outputs.speech_source import speech_source
    from gesture_synth.robot.retarget import avatar_retargeter
    retargeter, urdf = avatar_retargeter(urdf, retarget)
    retargeter = windowed_clearance(retargeter)
    synth = Synthesizer.load(model)
    plan = synth.plan_file(audio)                  # read and analysed block by block
    n_samples = int(round(plan.audio_s * WORKING_SR))
    tracks = [('HSMM synthesis', retargeter.apply(plan.trajectory))]
    if compare:
        from gesture_synth.motion.bvh import read_bvh
        from gesture_synth.motion.arm import arm_motion
        real = arm_motion(read_bvh(compare)).to_trajectory()
        base = baseline_motion(synth, n_samples / WORKING_SR, seed)
        tracks = [('real motion', retargeter.apply(real)), tracks[0],
                  ('baseline', retargeter.apply(base))]
    sound = speech_source(audio, n_samples, dtype=np.float32)
    return tracks, sound, plan, list(synth.model.class_names), urdf


def performance_trajectory(audio, *, model=None, urdf=None, retarget=None,
                           baseline: bool = False, seed: int = 0) -> tuple:
    """Return (retargeted trajectory, speech samples, URDF path) of a speech file.

    The synthesis (or, with ``baseline``, the §6.1 baseline seeded with ``seed``) in the
    avatar's joints. The speech is read block by block, for the plan or for its length, so
    a 2 h input is never held whole.
    """
    from gesture_synth.robot.retarget import avatar_retargeter
    retargeter, urdf = avatar_retargeter(urdf, retarget)
    retargeter = windowed_clearance(retargeter)      # bounded forward kinematics
    synth = Synthesizer.load(model)
    if baseline:
        check = audio_io.SpeechCheck(WORKING_SR)    # load_speech's checks, block by block
        for block in audio_io.audio_blocks(audio, sr=WORKING_SR):
            check.push(block)
        check.finish()
        n_samples = check.n_samples
        traj = baseline_motion(synth, n_samples / WORKING_SR, seed)
    else:
        plan = synth.plan_file(audio)
        n_samples, traj = int(round(plan.audio_s * WORKING_SR)), plan.trajectory
        del plan                                    # its prosody frames and labels
    return retargeter.apply(traj), n_samples, urdf
