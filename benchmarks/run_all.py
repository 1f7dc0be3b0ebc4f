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


"""Run every benchmark of ``benchmarks/`` and print their tables.

Usage: ``python benchmarks/run_all.py [--quick] [NAME ...]``; ``--quick`` is the CI smoke run.
Each ``bench_<name>.py`` exposes ``run(quick: bool) -> str`` returning a Markdown table:

- ``audio_sync``: the loudspeaker: speech onset at a PulseAudio null sink against the
  joint_states stream's shift from its plan, for say texts and a WAV, audio_player against a naive
  play-on-arrival peer (targets: median <= 10 ms, p95 <= 20 ms; ``--quick``: 2 goals each);
- ``cold_start``: the first call in a fresh process (issue 22): ``gesture-synth -h``,
  synthesize of a 3 s clip with the kernels compiled ahead of time and JIT with an empty
  and a warm numba cache, and UtterancePlanner.load() + first plan, each beside a peer
  (``--quick``: 2 runs a row);
- ``cpu_quota``: the live chain fed in real time inside a cgroup CPU quota (1, 0.5, 0.25,
  0.1 cores): per-chunk delay and the lag that holds, beside no quota (``--quick``: 10 s,
  1 and 0.5 cores; needs root and the cgroup v1 cpu controller, else only the peer);
- ``decode``: HSMM decoding of an hour of frames, offline and live, against peers;
- ``dynamixel``: one servo control cycle over a pty;
- ``features``: the prosody features against pitch trackers;
- ``joins``: a model's pool phrases joined back at their recorded times against the
  recording (kinetic-energy peaks per second, joins that hold the pose; ``--quick``: the
  shipped model);
- ``fuzz``: seeded adversarial messages to the subscriber node processes (crashes, hangs,
  peak RSS, joint_states and servo goal steps over the velocity limit) and the stop latency
  of every node (``--quick``: 100 messages a node, 2 stops; full: 100,000 and 20);
- ``long_input``: peak RSS and time of synthesize, export-bag vs speech length (issue 12);
  the offline hour: wall, peak RSS and a profile per part of synthesize, beside Praat's
  pitch analysis of the same speech (issue 22; ``--quick``: 1 min);
- ``quality``: does the motion follow the speech? 3-fold cross-validation on the real ZEGGS
  take, paper-faithful settings vs the defaults vs the shipped model, with baseline and real
  motion (``--quick``: the shipped model only, no training);
- ``node_start``: each node's process start to ready, cold (empty numba cache) and warm
  (``--quick``: one warm start a node, one cold start of prosody_node);
- ``ros_chain``: end-to-end latency of the live ROS graph;
- ``say``: sync of the say action's audio and motion (start stamps, first joint_states
  tick; target <= 20 ms), queueing (``--quick``: 2 utterances, full: 6);
- ``say_fuzz``: seeded attacks on the say surface (hostile goals, floods, cancel before
  accept, interrupt storms, say_text/say_cancel floods): crashes, hangs, peak RSS (<= 600
  MB), processes left, audio stamps, joint_states limits (``--quick``: one round of 245
  goals; full: rounds until 10,000 goals);
- ``streaming``: the live timing, quality against lag;
- ``training_scale``: ``train`` on 1, 10, 60 and 300 minutes of the synthetic speaker:
  time, CPU, peak RSS, model and pool size, synthesis cost per hour of speech, and the
  ``--jobs 2`` time against ``--jobs 1`` (``--quick``: 1 minute);
- ``utterance_context``: the ZEGGS take's held-out thirds cut at their pauses into
  utterances, planned one after another as the say action plans them, each alone or after
  the speech said before it: does a louder utterance move more (r across utterances), and
  the interior r within them (``--quick``: the first fold, one seed);
- ``unseen_speech``: models trained on the ZEGGS take on espeak-ng speech in eight voices
  (r, its reversed-audio control, KE in pauses, interior r against the ablations, and per
  model its decoding's energy r; ``--quick``: the shipped model, two voices).
"""

import argparse
import importlib.util
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent


def load(path: pathlib.Path):
    """Import a benchmark file as a module."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> int:
    """Run the chosen benchmarks (all by default) and print each table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='small inputs (CI smoke run)')
    parser.add_argument('names', nargs='*', help='benchmarks to run, e.g. decode features')
    args = parser.parse_args(argv)
    files = sorted(HERE.glob('bench_*.py'))
    if args.names:
        files = [f for f in files if f.stem[len('bench_'):] in args.names]
    failed = 0
    for path in files:
        start = time.perf_counter()
        print(f'\n## {path.stem}\n', flush=True)
        try:
            print(load(path).run(quick=args.quick))
        except Exception as exc:  # one broken benchmark must not hide the others
            failed += 1
            print(f'FAILED: {type(exc).__name__}: {exc}')
        print(f'\n({time.perf_counter() - start:.1f} s)', flush=True)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
