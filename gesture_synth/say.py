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

"""``gesture-synth say``: text (or another TTS's WAV) in, speech with arm gestures out.

Each text is spoken by the TTS front end (:mod:`gesture_synth.audio.tts`, espeak-ng by default),
planned whole (:class:`gesture_synth.synthesis.utterances.UtterancePlanner`) and put on an
:class:`~gesture_synth.synthesis.utterances.UtteranceQueue` one after the other, with rest between;
the timeline is then written as a video with the sound (:func:`gesture_synth.outputs.video.
render_video`), as BVH on the model's skeleton, as CSV of the robot's joint angles, and as
the WAV of the speech. Audio and motion of each utterance start at the same instant.
"""

import logging
import pathlib

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.robot.blend_defaults import BLEND_S
from gesture_synth.synthesis.utterance_defaults import CONTEXT_S, GAP_S
from gesture_synth.timing import HOP_S
from gesture_synth.motion.trajectory import Trajectory

log = logging.getLogger(__name__)


def speak_all(args) -> list:
    """Return the Speech of every text (TTS) and every --wav, in order."""
    from gesture_synth.audio.tts import load_wav, make_engine
    if not args.text and not args.wav:
        raise ParameterError('Nothing to say: give a text ("Hello, I am your robot.") or '
                             '--wav utterance.wav.')
    speeches = []
    if args.text:
        engine = make_engine(args.tts, voice=args.voice, rate_wpm=args.rate,
                             timeout_s=args.tts_timeout)
        speeches += [engine.synthesize(text) for text in args.text]
    speeches += [load_wav(path) for path in args.wav]
    return speeches


def plan_timeline(speeches, planner, *, gap_s: float = GAP_S, blend_s: float = BLEND_S):
    """Plan every utterance and queue them from time 0; return the queue.

    The arms rest at the robot's one rest pose (:mod:`gesture_synth.robot.rest_pose`), as
    the nodes' do.
    """
    from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector
    from gesture_synth.synthesis.utterances import UtteranceQueue
    rest = rest_vector(planner.joint_names, load_rest_pose())
    queue = UtteranceQueue(planner.joint_names, rest, blend_s=blend_s, gap_s=gap_s, lead_s=0.0,
                           velocity=planner.velocity_limits())
    for speech in speeches:
        queue.say(planner.plan(speech), now_s=0.0)
        planner.said(speech)
    return queue


def planned_timeline(queue, fps: float) -> Trajectory:
    """Return the model-channel plans of the queue's items on one grid from 0 (for BVH).

    Between utterances the pose moves linearly from one plan's last pose to the next's first.
    """
    parts = [(item.start_s, item.utterance.planned) for item in queue.items]
    names = list(parts[0][1].joint_names)
    times = np.concatenate([start + traj.times for start, traj in parts])
    pos = np.concatenate([traj.positions for _, traj in parts])
    keep = np.concatenate([[True], np.diff(times) > 1e-9])
    grid = np.arange(int(np.floor(queue.end_s() * fps + 1e-9)) + 1) / fps
    out = np.stack([np.interp(grid, times[keep], pos[keep, j]) for j in range(pos.shape[1])],
                   axis=1)
    return Trajectory(names, grid, out)


def class_track(queue) -> list:
    """Return every item's gesture segments on the timeline's 25 ms grid."""
    out = []
    for item in queue.items:
        offset = int(round(item.start_s / HOP_S))
        out += [(s, offset + a, n) for s, a, n in item.utterance.segments]
    return out


def context_s(args) -> float:
    """Return the speech context of ``--context`` [s]: the default, or none with ``--paper``."""
    if args.context is not None:
        return args.context
    return 0.0 if args.paper else CONTEXT_S


def main(args, synth_kwargs: dict = None) -> int:
    """Run ``gesture-synth say``; ``synth_kwargs`` are Synthesizer keywords (the rules)."""
    if not (args.output or args.bvh or args.csv or args.audio_out):
        raise ParameterError('Say where to write it: -o out.mp4, --bvh, --csv or --audio-out.')
    from gesture_synth.synthesis.speech_context import check_context_s
    from gesture_synth.synthesis.utterances import UtterancePlanner
    context = check_context_s(context_s(args))          # refused before the speech is made
    speeches = speak_all(args)
    planner = UtterancePlanner.load(args.model, urdf=args.urdf, retarget_config=args.retarget,
                                    context_s=context, **(synth_kwargs or {}))
    queue = plan_timeline(speeches, planner, gap_s=args.gap, blend_s=args.blend)
    end = queue.end_s()
    rate = speeches[0].sample_rate
    audio = queue.mix(0.0, end, rate)
    written = []
    if args.audio_out:
        import soundfile
        soundfile.write(args.audio_out, audio, rate, subtype='PCM_16')
        written.append(args.audio_out)
    if args.csv:
        from gesture_synth.outputs.files import write_csv_file
        written.append(write_csv_file(queue.render(0.0, end, planner.synth.fps), args.csv))
    if args.bvh:
        from gesture_synth.outputs.files import SynthesisResult, write_bvh_file
        synth = planner.synth
        result = SynthesisResult(planned_timeline(queue, synth.fps), class_track(queue),
                                 synth.fps, end, synth)
        written.append(write_bvh_file(result, args.bvh))
    if args.output:
        from gesture_synth.outputs.video import render_video
        motion = queue.render(0.0, end, max(args.fps, planner.synth.fps))
        written.append(render_video(
            [('speech + gestures', motion)], (audio, rate), args.output,
            urdf=str(planner.retarget.urdf), fps=args.fps, size=args.size,
            class_track=class_track(queue), class_names=list(planner.synth.model.class_names),
            progress=not args.quiet))
    print(f'{len(queue.items)} utterance(s), {end:.2f} s; audio and motion of each start '
          'together -> ' + ', '.join(str(pathlib.Path(w)) for w in written))
    return 0
