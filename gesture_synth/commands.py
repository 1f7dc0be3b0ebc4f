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


"""The subcommands of ``gesture-synth``: argument definitions and thin handlers.

Each ``args_<name>(parser)`` declares the options of one subcommand and each
``cmd_<name>(args)`` runs it by calling the core; neither holds an algorithm. The
``args_`` functions import nothing beyond the standard library and light constants modules:
the whole parser is built for every call (``gesture-synth -h`` included), so numpy, scipy
and numba are imported by the ``cmd_`` that needs them, not here (issue 22, cold start).
"""

import argparse
import os
import pathlib
import sys


# -- features ---------------------------------------------------------------------------
def args_features(p) -> None:
    """Options of ``gesture-synth features``."""
    p.add_argument('audio', help='speech file (WAV or FLAC, any rate, mono or stereo)')
    p.add_argument('-o', '--output', default='-', help='CSV file (default: standard output)')
    # None: the pitch tracker's own range (audio.pitch.FMIN_HZ, FMAX_HZ), not imported here
    p.add_argument('--fmin', type=float, default=None, help='lowest pitch [Hz] (default 60)')
    p.add_argument('--fmax', type=float, default=None, help='highest pitch [Hz] (default 500)')
    p.add_argument('--eq4', action='store_true',
                   help='also write the normalised eq. 4 features and their deltas')


def cmd_features(args) -> int:
    """Write one CSV row per 25 ms frame: time_s, intensity, f0_hz, confidence, ..."""
    from gesture_synth.audio.io import load_speech
    from gesture_synth.atomic import atomic_outputs
    from gesture_synth.audio.pitch import FMAX_HZ, FMIN_HZ
    from gesture_synth.audio.prosody import extract_frames, prosody_features, write_features_csv
    fmin = FMIN_HZ if args.fmin is None else args.fmin
    fmax = FMAX_HZ if args.fmax is None else args.fmax
    with atomic_outputs(args.output) as (out,):
        y, sr = load_speech(args.audio)
        frames = extract_frames(y, sr=sr, fmin=fmin, fmax=fmax)
        features = prosody_features(frames) if args.eq4 else None
        write_features_csv(sys.stdout if out == '-' else out, frames, features)
    return 0


# -- make-corpus ------------------------------------------------------------------------
def args_make_corpus(p) -> None:
    """Options of ``gesture-synth make-corpus``."""
    p.add_argument('-o', '--output', required=True, help='output directory')
    p.add_argument('--minutes', type=float, default=10.0, help='least total minutes')
    p.add_argument('--seed', type=int, default=0, help='random seed')
    p.add_argument('--stats', default=None,
                   help='speaker statistics YAML to calibrate to (default: the shipped '
                        'ZEGGS statistics)')


def cmd_make_corpus(args) -> int:
    """Make the synthetic speaker's recordings."""
    from gesture_synth.corpus.synthetic import make_corpus
    info = make_corpus(args.output, minutes=args.minutes, seed=args.seed, stats=args.stats)
    print(f'{info.n_utterances} utterances, {info.duration_s / 60:.1f} min in {info.out_dir}')
    return 0


# -- measure-speaker --------------------------------------------------------------------
def args_measure_speaker(p) -> None:
    """Options of ``gesture-synth measure-speaker``."""
    p.add_argument('--audio', nargs='+', required=True, help='speech files')
    p.add_argument('--bvh', nargs='+', required=True, help='their motion, one per file')
    p.add_argument('-o', '--output', required=True, help='statistics YAML to write')
    p.add_argument('--joints', nargs=4, default=None, metavar='JOINT',
                   help='the four arm joints (default LeftArm LeftForeArm RightArm '
                        'RightForeArm)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def cmd_measure_speaker(args) -> int:
    """Measure the gesture statistics of speech + motion pairs into a YAML file."""
    from gesture_synth.atomic import check_target
    from gesture_synth.corpus.speaker_stats import measure_files, write_stats
    from gesture_synth.motion.arm import DEFAULT_ARM_JOINTS
    check_target(args.output)
    stats = measure_files(args.audio, args.bvh, args.joints or DEFAULT_ARM_JOINTS,
                          progress=not args.quiet)
    command = ' '.join(['gesture-synth measure-speaker --audio', *args.audio, '--bvh',
                        *args.bvh, '-o', args.output]
                       + (['--joints', *args.joints] if args.joints else []))
    out = write_stats(args.output, stats, command=command, sources=args.audio)
    s = stats['speed']
    print(f'{len(args.audio)} take(s), {stats["duration_s"]:.1f} s: mean joint speed '
          f'{s["mean_deg_s"]:.0f} deg/s, still {100 * s["still_fraction_speaking"]:.0f} % '
          f'while speaking, {stats["strokes"]["per_second_speaking"]:.2f} strokes/s -> {out}')
    return 0


# -- train ------------------------------------------------------------------------------
def args_train(p) -> None:
    """Options of ``gesture-synth train``."""
    p.add_argument('folder', nargs='?', help='folder of X.wav + X.bvh pairs (+ X.seeds.csv)')
    p.add_argument('--audio', nargs='+', default=[], help='speech files (instead of a folder)')
    p.add_argument('--bvh', nargs='+', default=[], help='motion files, one per speech file')
    p.add_argument('--seeds', nargs='+', default=[],
                   help='labelled seed spans (CSV label,start_s,end_s or TextGrid), one per pair')
    p.add_argument('-o', '--output', required=True, help='model file to write (.npz)')
    p.add_argument('--mode', choices=('semi', 'unsupervised'), default=None,
                   help='gesture clustering (default: semi if seed spans are given)')
    p.add_argument('--prosody-branches', type=int, default=None, help='M_p (default 16)')
    p.add_argument('--prosody-states', type=int, default=None, help='N_p (default 3)')
    p.add_argument('--gesture-branches', type=int, default=None,
                   help='M_g for unsupervised clustering (default: the count of 3-40 with the '
                        'best held-out likelihood)')
    p.add_argument('--gesture-states', type=int, default=None, help='N_g (default 10)')
    p.add_argument('--joints', nargs=4, default=None, metavar='JOINT',
                   help='the four arm joints of the BVH (default LeftArm LeftForeArm '
                        'RightArm RightForeArm)')
    p.add_argument('--n-iter', type=int, default=None,
                   help='Baum-Welch iterations (default 15)')
    p.add_argument('--seed', type=int, default=None, help='random seed (default 0)')
    p.add_argument('--level-emission', action=argparse.BooleanOptionalAction, default=None,
                   help="the HSMM also observes each frame's speech level (a second emission "
                        'stream, not in the paper; default on, README)')
    p.add_argument('--energy-classes', action=argparse.BooleanOptionalAction, default=None,
                   help='split each gesture class into its calm and vivid phrases (two HSMM '
                        'states, not in the paper; default on, README)')
    p.add_argument('--emission-unit', choices=('phrase', 'frame'), default=None,
                   help="what one observation of the HSMM's emission matrix B is: a phrase "
                        '(its label distribution; default, not in the paper, README) or a '
                        'frame (eq. 14 as printed)')
    p.add_argument('--plot', default=None, help='duration histogram PNG (default: beside -o)')
    p.add_argument('--jobs', type=int, default=1,
                   help='processes for the per-take work (features, E-steps, decoding); -1: '
                        'one per core (default 1; the model is the same for any number)')
    p.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                   help='run the per-take work on this Dask scheduler\'s workers instead '
                        '(the cluster extra; README)')
    p.add_argument('--quiet', action='store_true', help='no progress bars')


def cmd_train(args) -> int:
    """Train a model, print its summary and write the Fig. 5-like duration plot."""
    from gesture_synth.errors import ParameterError
    from gesture_synth.atomic import atomic_outputs
    from gesture_synth.evaluation.plots import duration_histograms
    from gesture_synth.model.training import default_settings, find_recordings, Recording, train
    if args.folder:
        recordings = find_recordings(args.folder)
    else:
        if not args.audio or len(args.audio) != len(args.bvh):
            raise ParameterError('Give a folder, or as many --bvh files as --audio files '
                                 f'(got {len(args.audio)} audio, {len(args.bvh)} bvh).')
        if args.seeds and len(args.seeds) != len(args.audio):
            raise ParameterError('Give one --seeds file per --audio file.')
        seeds = args.seeds or [None] * len(args.audio)
        recordings = [Recording(pathlib.Path(a), pathlib.Path(b), s and pathlib.Path(s))
                      for a, b, s in zip(args.audio, args.bvh, seeds)]
    settings = default_settings(recordings, **training_options(args))
    out = pathlib.Path(args.output)
    plot = pathlib.Path(args.plot) if args.plot else out.with_suffix('.durations.png')
    with atomic_outputs(out, plot) as (tmp_model, tmp_plot):
        model, report = train(recordings, settings, progress=not args.quiet, jobs=args.jobs,
                              scheduler=args.scheduler)
        model.save(tmp_model)
        duration_histograms(report.prosodic_unit_durations_s, report.gesture_durations_s,
                            tmp_plot)
    print(report.summary())
    print(f'model: {out}\nduration histograms: {plot}')
    return 0


def training_options(args) -> dict:
    """Return the training settings named on the command line (None: the default)."""
    return {'mode': args.mode, 'prosody_branches': args.prosody_branches,
            'prosody_states': args.prosody_states, 'gesture_branches': args.gesture_branches,
            'gesture_states': args.gesture_states, 'n_iter': args.n_iter, 'seed': args.seed,
            'joints': args.joints, 'level_emission': args.level_emission,
            'energy_classes': args.energy_classes, 'emission_unit': args.emission_unit}


# -- the rules beyond the paper ----------------------------------------------------------
def add_rule_arguments(p) -> None:
    """Options that switch the rules beyond the paper on or off (synthesize, say)."""
    on_off = argparse.BooleanOptionalAction
    p.add_argument('--rest-in-pauses', action=on_off, default=None,
                   help='hold the arms still in the speech\'s pauses (default: on)')
    p.add_argument('--stroke-retiming', dest='align_beats', action=on_off, default=None,
                   help='move the strokes onto the prosodic peaks (default: on)')
    p.add_argument('--unit-split', dest='split_phrases', action=on_off, default=None,
                   help='realise a long phrase by several units of its class (default: on)')
    p.add_argument('--paper', action='store_true',
                   help='the system as printed in the paper: eq. 17 with w = 1, one unit per '
                        'phrase, none of the rules (a rule named too is turned back on); with '
                        'a model trained with --no-energy-classes --no-level-emission, the '
                        "paper's HSMM too")


def rule_options(args) -> dict:
    """Return the Synthesizer keywords of the rule switches on the command line."""
    from gesture_synth.synthesis.synthesizer import rule_switches
    return rule_switches(paper=args.paper, rest_in_pauses=args.rest_in_pauses,
                         align_beats=args.align_beats, split_phrases=args.split_phrases)


# -- synthesize -------------------------------------------------------------------------
def args_synthesize(p) -> None:
    """Options of ``gesture-synth synthesize``."""
    p.add_argument('audio', help='speech file (WAV or FLAC)')
    p.add_argument('-m', '--model', default=None, help='model file (default: the shipped one)')
    p.add_argument('-o', '--output', default=None, help='BVH file on the model skeleton')
    p.add_argument('--csv', default=None, help='also write joint angles as CSV [rad]')
    p.add_argument('--npz', default=None, help='also write times, angles, labels as NPZ')
    p.add_argument('--alpha', type=float, default=None, help='unit selection α (eq. 21)')
    p.add_argument('--beta', type=float, default=None, help='unit selection β (eq. 21)')
    p.add_argument('--baseline', action='store_true',
                   help='the paper\'s baseline instead (random phrases, continuity only)')
    p.add_argument('--seed', type=int, default=0, help='random seed of the baseline')
    add_rule_arguments(p)


def cmd_synthesize(args) -> int:
    """Synthesize arm motion for a speech file and write it."""
    from gesture_synth.errors import ParameterError
    from gesture_synth.atomic import atomic_outputs
    from gesture_synth.outputs import files as outputs
    from gesture_synth.performance import synthesize_file
    if not (args.output or args.csv or args.npz):
        raise ParameterError('Say where to write the motion: -o out.bvh, --csv, or --npz.')
    with atomic_outputs(args.output, args.csv, args.npz) as (bvh, csv, npz):
        result = synthesize_file(args.audio, model_path=args.model, alpha=args.alpha,
                                 beta=args.beta, baseline=args.baseline, seed=args.seed,
                                 synth_kwargs=rule_options(args))
        outputs.write_to(result, bvh=bvh, csv=csv, npz=npz)
    written = [p for p in (args.output, args.csv, args.npz) if p]
    traj = result.trajectory
    print(f'{len(traj)} frames ({len(traj) / result.fps:.2f} s, speech '
          f'{result.audio_s:.2f} s), {len(result.segments)} gesture phrases -> '
          + ', '.join(str(w) for w in written))
    return 0


# -- build-kernels ------------------------------------------------------------------------
def args_build_kernels(p) -> None:
    """Options of ``gesture-synth build-kernels`` (none)."""


def cmd_build_kernels(args) -> int:
    """Compile the package's numba kernels ahead of time into one C extension, once.

    Afterwards a fresh process runs them without importing numba (about a second saved
    at every start: :mod:`gesture_synth.kernels`); ``scripts/setup.sh`` runs this after
    the install. Needs a C compiler; without the extension every kernel runs JIT.
    """
    from gesture_synth.kernels import build
    build()
    return 0


# -- warm-up ----------------------------------------------------------------------------
def args_warm_up(p) -> None:
    """Options of ``gesture-synth warm-up``."""
    p.add_argument('-m', '--model', default=None, help='model file (default: the shipped one)')


def cmd_warm_up(args) -> int:
    """Compile the kernels of the synthesis, its files and the live chain into numba's cache.

    After an install the cache is empty, and the first synthesize or node start compiles
    every kernel: 13 s on an idle 2-core machine, a minute under load, which a chain's
    ``wait_timeout_s`` can run out on. This runs both timings once on
    :func:`~gesture_synth.audio.warm_up_sound.warm_up_sound`, as a node's start does,
    so that every later process only loads the compiled code. Kernels that run compiled
    ahead of time (``build-kernels``) need no cache.
    """
    import time
    import numpy as np
    from gesture_synth.kernels import REGISTRY
    from gesture_synth.motion.bvh import format_frames
    from gesture_synth.outputs.files import format_csv_rows
    from gesture_synth.synthesis.live import split_lag
    from gesture_synth.audio.warm_up_sound import warm_up_sound
    from gesture_synth.synthesis.stream_policy import warm_up
    from gesture_synth.synthesis.synthesizer import Synthesizer
    from gesture_synth.timing import WORKING_SR
    start = time.perf_counter()
    synth = Synthesizer.load(args.model)
    synth.plan(warm_up_sound(), WORKING_SR)                     # the utterance timing
    warm_up(synth, *split_lag(synth.lag_s))                     # the live chain
    format_frames(np.array([[0.0, 0.5], [0.0, -0.25]]))         # a BVH file's frame lines
    format_csv_rows(np.array([[0.0, 1.0, -0.5]]))               # and a CSV file's rows
    cache = os.environ.get('NUMBA_CACHE_DIR') or 'the __pycache__ folders beside the sources'
    routes = [k.route for k in REGISTRY.values() if k.route]
    print(f'gesture-synth warm-up: synthesis and live chain compiled in '
          f'{time.perf_counter() - start:.1f} s; of their {len(routes)} kernels called from '
          f'Python {routes.count("aot")} ran compiled ahead of time, {routes.count("jit")} JIT '
          f'(numba cache: {cache})')
    return 0


# -- evaluate / tune ----------------------------------------------------------------------
def _held_out_arguments(p) -> None:
    """Options shared by evaluate and tune: the held-out pairs, model and output."""
    p.add_argument('folder', nargs='?', help='folder of held-out X.wav + X.bvh pairs')
    p.add_argument('--audio', nargs='+', default=[], help='held-out speech files')
    p.add_argument('--bvh', nargs='+', default=[], help='their real motion, one per file')
    p.add_argument('-m', '--model', default=None, help='model file (default: the shipped one)')
    p.add_argument('-o', '--output', default='evaluation', help='folder for tables and PNGs')
    p.add_argument('--seed', type=int, default=0, help='random seed (baseline, chance)')
    p.add_argument('--shifts', type=int, default=10, help='shifts per chance control')


def args_evaluate(p) -> None:
    """Options of ``gesture-synth evaluate``."""
    _held_out_arguments(p)
    p.add_argument('--alpha', type=float, default=None, help='unit selection α')
    p.add_argument('--beta', type=float, default=None, help='unit selection β')
    p.add_argument('--folds', type=int, default=None, metavar='K',
                   help='K-fold cross-validation over the pairs laid end to end: train on '
                        'K-1 contiguous blocks (train\'s defaults), score the held-out one '
                        'beside its controls; with -m, synthesize with that model instead')
    p.add_argument('--training-seeds', type=int, default=1, metavar='N',
                   help='with --folds: train every fold N times (training seeds 0..N-1) and '
                        'report each fold as mean ± sd over them')
    p.add_argument('--timing', choices=('utterance', 'live'), default='utterance',
                   help='with --folds: synthesize each held-out piece whole (utterance) or '
                        'stream it through the live timing with its lag (--synth lag_s=1.0)')
    p.add_argument('--ablation-draws', type=int, default=None, metavar='N',
                   help='with --folds: realise each random ablation N times per fold '
                        'training and score their mean (default 3)')
    p.add_argument('--training', action='append', default=[], metavar='NAME=VALUE',
                   help='with --folds: a training setting to override, e.g. '
                        'emission_weight=1.0 (repeatable)')
    p.add_argument('--synth', action='append', default=[], metavar='NAME=VALUE',
                   help='with --folds: a Synthesizer keyword argument, e.g. amplitude=0.8 '
                        '(repeatable)')


def held_out_recordings(args) -> list:
    """Return the held-out pairs named on the command line (folder or --audio/--bvh)."""
    from gesture_synth.errors import ParameterError
    from gesture_synth.model.training import find_recordings, Recording
    if args.folder:
        return find_recordings(args.folder)
    if not args.audio or len(args.audio) != len(args.bvh):
        raise ParameterError('Give a folder, or as many --bvh files as --audio files.')
    return [Recording(pathlib.Path(a), pathlib.Path(b)) for a, b in zip(args.audio, args.bvh)]


def weights_given(args) -> dict:
    """Return the unit-selection weights named on the command line (``--alpha``, ``--beta``)."""
    return {k: v for k, v in (('alpha', args.alpha), ('beta', args.beta)) if v is not None}


def parse_assignments(items, option: str) -> dict:
    """Turn ``NAME=VALUE`` strings into a dict; values are read as JSON where they can be."""
    import json
    from gesture_synth.errors import ParameterError
    out = {}
    for item in items or []:
        key, sep, value = str(item).partition('=')
        if not sep or not key.strip():
            raise ParameterError(f'{option} {item!r}: write NAME=VALUE, e.g. '
                                 f'{option} emission_weight=1.0.')
        try:
            parsed = json.loads(value)
        except ValueError:
            parsed = {'None': None, 'True': True, 'False': False}.get(value, value)
        out[key.strip().replace('-', '_')] = parsed
    return out


def cmd_evaluate(args) -> int:
    """HSMM synthesis vs baseline vs real motion on held-out pairs (table + PNG)."""
    from gesture_synth.errors import ParameterError
    from gesture_synth.evaluation.paper import evaluate_held_out, write_report
    from gesture_synth.synthesis.synthesizer import Synthesizer
    if args.folds is not None:
        return crossval(args)
    if (args.training or args.synth or args.training_seeds != 1 or args.timing != 'utterance'
            or args.ablation_draws is not None):
        raise ParameterError('--training, --training-seeds, --timing, --ablation-draws and '
                             '--synth only apply with --folds K (evaluate --folds K DIR '
                             '--synth NAME=VALUE).')
    out = pathlib.Path(args.output)
    synth = Synthesizer.load(args.model, **weights_given(args))
    table = evaluate_held_out(synth, held_out_recordings(args), out, seed=args.seed,
                              n_shifts=args.shifts)
    print(table)
    print(f'\nwritten: {out / "evaluation.md"}, {out / "evaluation.png"}, '
          f'{write_report(out)}')
    return 0


def crossval(args) -> int:
    """Run ``evaluate --folds K``: print the table, write it, a PNG, JSON and report.md."""
    from gesture_synth.evaluation.ablations import ABLATION_DRAWS
    from gesture_synth.evaluation.crossval import check_folds, cross_validate, write_outputs
    from gesture_synth.evaluation.paper import write_report
    from gesture_synth.model.gesture_model import GestureModel
    k = check_folds(args.folds)
    synth_kwargs = weights_given(args)
    synth_kwargs.update(parse_assignments(args.synth, '--synth'))
    model = GestureModel.load(args.model) if args.model else None
    result = cross_validate(held_out_recordings(args), k,
                            training_overrides=parse_assignments(args.training, '--training'),
                            synth_kwargs=synth_kwargs, model=model, seed=args.seed,
                            n_shifts=args.shifts, training_seeds=args.training_seeds,
                            timing=args.timing,
                            ablation_draws=(ABLATION_DRAWS if args.ablation_draws is None
                                            else args.ablation_draws))
    md, png = write_outputs(result, args.output)
    print(result.table())
    print(f'\nwritten: {md}, {png}, {md.with_suffix(".json")}, '
          f'{write_report(pathlib.Path(args.output))}')
    return 0


def args_tune(p) -> None:
    """Options of ``gesture-synth tune``."""
    _held_out_arguments(p)
    p.add_argument('--steps', type=int, default=6, help='grid points per weight (0..1)')
    p.add_argument('--train', default=None,
                   help='folder of training pairs: also sweep the prosody clustering (§6.3)')
    p.add_argument('--prosody-branches', type=int, nargs='+', default=[10, 12, 14, 16, 18],
                   help='M_p values of the prosody sweep (with --train)')
    p.add_argument('--prosody-states', type=int, nargs='+', default=[2, 3, 4, 5],
                   help='N_p values of the prosody sweep (with --train)')
    p.add_argument('--n-iter', type=int, default=15, help='Baum-Welch iterations (sweep)')


def cmd_tune(args) -> int:
    """Sweep (α, β) on held-out pairs and draw Fig. 6-like maps."""
    from gesture_synth.evaluation.paper import tune_weights, write_report
    from gesture_synth.synthesis.synthesizer import Synthesizer
    out = pathlib.Path(args.output)
    synth = Synthesizer.load(args.model)
    print(tune_weights(synth, held_out_recordings(args), out, steps=args.steps,
                       seed=args.seed))
    if args.train:
        from gesture_synth.evaluation.paper import prosody_sweep
        from gesture_synth.model.training import find_recordings
        print(prosody_sweep(find_recordings(args.train), held_out_recordings(args), out,
                            branches=args.prosody_branches, states=args.prosody_states,
                            n_iter=args.n_iter, seed=args.seed))
    print(f'report: {write_report(out)}')
    return 0


# -- render / export-bag -----------------------------------------------------------------
def _performance_arguments(p) -> None:
    """Add the speech and model options of render and export-bag."""
    p.add_argument('audio', help='speech file (WAV or FLAC)')
    p.add_argument('-m', '--model', default=None, help='model file (default: the shipped one)')


def _robot_arguments(p, robot: str) -> None:
    """Add the URDF and retargeting options of render and export-bag."""
    p.add_argument('--urdf', default=None, help=f'{robot} URDF (default: urdf/avatar.urdf)')
    p.add_argument('--retarget', default=None,
                   help='retargeting YAML (default: config/retarget.yaml)')


def args_render(p) -> None:
    """Options of ``gesture-synth render``."""
    _performance_arguments(p)
    p.add_argument('-o', '--output', required=True, help='MP4 file to write')
    p.add_argument('--compare', metavar='REAL.bvh', default=None,
                   help='also show this real motion and the baseline, side by side (§6.5)')
    _robot_arguments(p, 'avatar')
    p.add_argument('--fps', type=float, default=30.0, help='video frame rate')
    p.add_argument('--size', type=int, nargs=2, default=None, metavar=('W', 'H'),
                   help='frame size in pixels')
    p.add_argument('--seed', type=int, default=0, help='random seed of the baseline')
    p.add_argument('--still', default=None, help='also write one frame as PNG')
    p.add_argument('--still-time', type=float, default=None, help='time of that frame [s]')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def cmd_render(args) -> int:
    """Render the avatar with the synthesized (and optionally real and baseline) motion."""
    from gesture_synth.atomic import atomic_outputs
    from gesture_synth.outputs.video import render_still, render_video
    from gesture_synth.performance import performance_tracks
    with atomic_outputs(args.output, args.still) as (video, still):
        shown, sound, plan, names, urdf = performance_tracks(
            args.audio, model=args.model, urdf=args.urdf, retarget=args.retarget,
            compare=args.compare, seed=args.seed)
        common = dict(urdf=str(urdf), size=args.size, class_track=plan.segments,
                      prosody=plan.frames, class_names=names)
        render_video(shown, sound, video, fps=args.fps, progress=not args.quiet, **common)
        if still:
            render_still(shown, sound, still, t_s=args.still_time, **common)
    print(f'video: {args.output}')
    if args.still:
        print(f'still: {args.still}')
    return 0


def args_export_bag(p) -> None:
    """Options of ``gesture-synth export-bag``."""
    _performance_arguments(p)
    p.add_argument('-o', '--output', required=True, help='bag folder to create')
    _robot_arguments(p, 'robot')
    p.add_argument('--rate', type=float, default=50.0, help='joint state rate [Hz]')
    p.add_argument('--baseline', action='store_true',
                   help='the paper\'s baseline instead of the HSMM synthesis')
    p.add_argument('--seed', type=int, default=0, help='random seed of the baseline')


def cmd_export_bag(args) -> int:
    """Write joint states, TF, robot description and audio as a rosbag2."""
    from gesture_synth.atomic import atomic_outputs
    from gesture_synth.outputs.bag import export_bag, require_rosbags
    from gesture_synth.performance import performance_trajectory
    from gesture_synth.timing import WORKING_SR
    require_rosbags()                               # before the synthesis, not after it
    with atomic_outputs(directories=[args.output]) as (folder,):
        traj, n_samples, urdf = performance_trajectory(
            args.audio, model=args.model, urdf=args.urdf, retarget=args.retarget,
            baseline=args.baseline, seed=args.seed)
        export_bag(folder, traj, args.audio, urdf_path=str(urdf), rate_hz=args.rate,
                   n_samples=n_samples)
    duration_s = n_samples / WORKING_SR
    out = args.output
    print(f'bag: {out} ({duration_s:.2f} s; play with `ros2 bag play {out}`)')
    return 0


# -- dxl-emulator -----------------------------------------------------------------------
def args_dxl_emulator(p) -> None:
    """Options of ``gesture-synth dxl-emulator``."""
    p.add_argument('--config', default='config/dynamixel.yaml',
                   help='the ROS 2 parameter file naming the joints (id, model)')
    p.add_argument('--time-scale', type=float, default=1.0,
                   help='simulated seconds per real second of servo motion')


def cmd_dxl_emulator(args) -> int:
    """Serve emulated servos on a pseudo-terminal until Ctrl-C."""
    from gesture_synth.robot.dynamixel.emulator import main_emulator
    return main_emulator(args)


# -- say --------------------------------------------------------------------------------
def args_say(p) -> None:
    """Options of ``gesture-synth say``."""
    from gesture_synth.audio.tts_defaults import DEFAULT_VOICE, TIMEOUT_S
    from gesture_synth.robot.blend_defaults import BLEND_S
    from gesture_synth.synthesis.utterance_defaults import CONTEXT_S, GAP_S
    p.add_argument('text', nargs='*',
                   help='what to say; several texts are said one after another')
    p.add_argument('--wav', action='append', default=[], metavar='UTTERANCE.wav',
                   help='an utterance another TTS wrote, instead of (or after) the texts '
                        '(repeatable)')
    p.add_argument('--voice', default=DEFAULT_VOICE,
                   help=f'voice name (espeak-ng: `espeak-ng --voices`), default {DEFAULT_VOICE}; '
                        'a name, never a path')
    p.add_argument('--rate', type=int, default=160, help='speaking rate [words/min]')
    p.add_argument('--tts', default='espeak-ng',
                   help='the TTS engine: espeak-ng, or "command:<command line>" with {text}, '
                        '{wav}, {voice} fields (e.g. "command:pico2wave -w {wav} {text}"); '
                        'the text is always passed as data, never as an option')
    p.add_argument('--tts-timeout', type=float, default=TIMEOUT_S, metavar='S',
                   help=f'longest one TTS call may take [s] (default {TIMEOUT_S:g}); then it '
                        'and every process it started are killed')
    p.add_argument('-m', '--model', default=None, help='model file (default: the shipped one)')
    p.add_argument('-o', '--output', default=None, help='MP4 video with the speech')
    p.add_argument('--bvh', default=None, help='BVH on the model\'s skeleton')
    p.add_argument('--csv', default=None, help='robot joint angles over time [rad]')
    p.add_argument('--audio-out', default=None, metavar='SPEECH.wav',
                   help='the speech track as WAV')
    p.add_argument('--urdf', default=None, help='robot/avatar URDF (default: urdf/avatar.urdf)')
    p.add_argument('--retarget', default=None,
                   help='retargeting YAML (default: config/retarget.yaml)')
    p.add_argument('--gap', type=float, default=GAP_S,
                   help=f'rest between utterances [s] (default {GAP_S:g})')
    p.add_argument('--blend', type=float, default=BLEND_S,
                   help=f'time to rise from and return to rest [s] (default {BLEND_S:g})')
    p.add_argument('--context', type=float, default=None, metavar='S',
                   help='plan each utterance after the last S seconds of the ones said before '
                        f'it, its speaker\'s recent speech (default {CONTEXT_S:g}; 0 with '
                        '--paper); 0: each on its own, as the paper (README)')
    p.add_argument('--fps', type=float, default=30.0, help='video frame rate')
    p.add_argument('--size', type=int, nargs=2, default=None, metavar=('W', 'H'),
                   help='video frame size in pixels')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    add_rule_arguments(p)


def cmd_say(args) -> int:
    """Speak texts (or take another TTS's WAVs) and write them with gestures."""
    from gesture_synth.atomic import check_target
    from gesture_synth.say import main
    for path in (args.output, args.bvh, args.csv, args.audio_out):
        if path:
            check_target(path)     # refused before the speech is made, not after
    return main(args, rule_options(args))
