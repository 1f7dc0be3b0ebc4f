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


"""The ``gesture-synth`` command: one entry point, one subcommand per job.

Each subcommand lives in the module that does the work; this file only parses arguments
and turns the package's errors into one-line messages (exit status 2, no traceback).
"""

import argparse
import functools
import importlib
import logging
import os
import sys
import warnings
from typing import NoReturn

from gesture_synth.errors import GestureSynthError
from gesture_synth.process_exit import finish

#: Subcommands of a few seconds' work, run with one BLAS thread (see :func:`one_blas_thread`).
ONE_BLAS_THREAD = frozenset({'features', 'synthesize', 'say'})

#: subcommand -> (module, function, one-line help). The function takes the parsed args.
COMMANDS = {
    'features': ('gesture_synth.commands', 'cmd_features',
                 'write the per-frame prosody features of a speech file as CSV'),
    'make-corpus': ('gesture_synth.commands', 'cmd_make_corpus',
                    'make the synthetic speaker: espeak-ng speech + procedural arm motion'),
    'measure-speaker': ('gesture_synth.commands', 'cmd_measure_speaker',
                        'measure a speaker\'s gesture statistics from speech + motion pairs'),
    'train': ('gesture_synth.commands', 'cmd_train',
              'learn a gesture model from speech + motion-capture pairs'),
    'synthesize': ('gesture_synth.commands', 'cmd_synthesize',
                   'make arm motion (BVH/CSV/NPZ) for a speech file'),
    'evaluate': ('gesture_synth.commands', 'cmd_evaluate',
                 'HSMM synthesis vs baseline vs real motion on held-out pairs'),
    'tune': ('gesture_synth.commands', 'cmd_tune',
             'sweep unit-selection weights (alpha, beta) as in the paper, §6.4'),
    'render': ('gesture_synth.commands', 'cmd_render',
               'render the avatar to MP4 with the speech (front and side views)'),
    'export-bag': ('gesture_synth.commands', 'cmd_export_bag',
                   'write a performance as a rosbag2 (MCAP) that ros2 bag play and Foxglove read'),
    'dxl-emulator': ('gesture_synth.commands', 'cmd_dxl_emulator',
                     'emulate the Dynamixel servos of a configuration on a pseudo-terminal'),
    'say': ('gesture_synth.commands', 'cmd_say',
            'say a text (espeak-ng or any TTS) with arm gestures: MP4 with sound, BVH, CSV'),
    'build-kernels': ('gesture_synth.commands', 'cmd_build_kernels',
                      'compile the numba kernels ahead of time into a C extension (setup)'),
    'warm-up': ('gesture_synth.commands', 'cmd_warm_up',
                'compile the synthesis and live-chain kernels once, after an install'),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every subcommand's options."""
    from gesture_synth import commands
    parser = argparse.ArgumentParser(prog='gesture-synth', description=__doc__.splitlines()[0])
    parser.add_argument('-v', '--verbose', action='store_true', help='log progress details')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name, (_, func, help_text) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        getattr(commands, 'args_' + func[len('cmd_'):])(sp)
        sp.set_defaults(_target=COMMANDS[name])
    return parser


def main(argv=None) -> int:
    """Run ``gesture-synth`` with ``argv`` (default: the process arguments)."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format='%(levelname)s %(name)s: %(message)s')
    module, func, _ = args._target
    prefix = f'gesture-synth {args.command}'
    warnings.showwarning = functools.partial(_one_line_warning, prefix)
    try:
        return int(getattr(importlib.import_module(module), func)(args) or 0)
    except GestureSynthError as exc:
        print(f'{prefix}: error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:   # a file the checks did not foresee: still one line
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'{prefix}: error: {where}{exc.strerror or exc}; check the path and its '
              'permissions', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def run() -> NoReturn:
    """Run :func:`main` on the process arguments and exit without the interpreter's teardown.

    The console script and ``python -m gesture_synth.cli``: the teardown of numba's objects
    cost 0.3-0.4 s after the work was done (:mod:`gesture_synth.process_exit`). A short
    subcommand gets one BLAS thread first (:func:`one_blas_thread`) and an allocator that
    keeps freed memory (:func:`gesture_synth.allocator.keep_freed_memory`).
    """
    if one_blas_thread(sys.argv[1:]):
        from gesture_synth.allocator import keep_freed_memory
        keep_freed_memory()
    finish(main())


def one_blas_thread(argv: list) -> bool:
    """Give numpy's OpenBLAS one thread if ``argv`` runs a short subcommand (before numpy).

    OpenBLAS starts a thread per core, and its idle threads spin after every call: 0.3 s
    CPU of the 3 s ``synthesize`` (1.44-1.63 -> 1.15-1.35 s CPU, 4 runs each), which on a
    loaded machine is taken from the work itself. Its matrices are small, and the output
    is bit-identical (BVH, CSV and NPZ of examples/hello.wav and of its first 3 s). A
    thread count set by the user is kept. Returns whether ``argv`` runs such a subcommand.
    """
    command = next((a for a in argv if not a.startswith('-')), None)
    if command in ONE_BLAS_THREAD:
        os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    return command in ONE_BLAS_THREAD


def _one_line_warning(prefix, message, category, filename, lineno, file=None,
                      line=None) -> None:
    """Print a warning as one line, ``gesture-synth CMD: warning: ...``, without source."""
    print(f'{prefix}: warning: {message}', file=file or sys.stderr)


if __name__ == '__main__':
    run()
