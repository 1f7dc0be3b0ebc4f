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

"""The package's numba kernels: compiled ahead of time when built, by numba's JIT otherwise.

Importing numba costs 0.3-0.4 s and setting up its CPU target at the first kernel call
0.6 s more (it imports scipy.linalg): most of a fresh ``gesture-synth synthesize`` of a
3 s clip (issue 22, cold start). So the kernels are compiled once, at setup
(``gesture-synth build-kernels``, which ``scripts/setup.sh`` runs), with ``numba.pycc``
into one C extension beside this module (``_aot_kernels``, with the sidecar
``_aot_kernels.json``); a process that finds it valid calls the compiled functions and
never imports numba.

A kernel is a function decorated with :func:`kernel` in place of ``@njit(cache=True)``,
given the argument types of its compiled forms in numba's notation. It becomes a
:class:`Kernel`, which resolves once, at its first call:

- to the extension's functions, if the extension is built (for this Python, numpy, numba
  and CPU) and the source files of the kernel's module, and of the modules of the kernels it
  calls, hash to what they did at build time, so that an edited kernel never runs stale
  compiled code. Each call then checks its arguments against the compiled types (dtype,
  dimensions, alignment, C order, writeable; the scalars' types), because pycc checks
  none (a float32 array where float64 was compiled crashed the process), and calls the
  JIT form on any mismatch: the JIT form compiles the types it is given, as before;
- otherwise to ``numba.njit(cache=True, **options)`` of the function, numba imported then.

Kernels call one another inside numba code, where a callee must be a numba dispatcher: the
JIT forms of a module's kernels are made together, in a copy of the module's namespace in
which every kernel is its dispatcher. A kernel given no types (a callee only, or one that
pycc cannot compile, such as a LAPACK call) is always JIT. Both the ahead-of-time and the
JIT forms are bit-identical (``test/test_kernels.py``).

pycc compiles an exported function with numba's default flags, so a kernel with types
takes no options but ``nogil=True``, which only changes the Python wrapper: its compiled
form releases the GIL while it runs as its JIT form does (:func:`_nogil`), so that two
threads can run kernels at once (YIN's halves of a file, issue 22). Options that change
the code (``fastmath``, ``error_model``) go on the kernels it calls, compiled by their own
dispatchers.

``GESTURE_SYNTH_JIT=1`` (or numba's own ``NUMBA_DISABLE_JIT=1``) in the environment makes
every kernel JIT, whatever is built.
"""

import contextlib
import functools
import hashlib
import importlib
import json
import logging
import os
import pathlib
import platform
import sys
import threading
import time
import types

import numpy as np

#: Environment variable that, set to 1, ignores the compiled extension.
ENV_JIT = 'GESTURE_SYNTH_JIT'
#: The extension's module name, and its sidecar (types and source hashes of its kernels).
EXTENSION = 'gesture_synth._aot_kernels'
MANIFEST = pathlib.Path(__file__).resolve().parent / '_aot_kernels.json'
#: Every module that defines kernels (``test/test_kernels.py`` checks the list).
KERNEL_MODULES = (
    'gesture_synth.audio.iir', 'gesture_synth.audio.pitch', 'gesture_synth.audio.prosody',
    'gesture_synth.audio.rhythm', 'gesture_synth.audio.speech_level',
    'gesture_synth.audio.streaming',
    'gesture_synth.motion._repr_kernel', 'gesture_synth.motion._slew_kernel',
    'gesture_synth.model._branch_kernels',
    'gesture_synth.model._hsmm_kernels', 'gesture_synth.model.clustering_online',
    'gesture_synth.outputs._csv_kernel',
    'gesture_synth.synthesis._rest_kernel', 'gesture_synth.synthesis.animation',
    'gesture_synth.evaluation.correlation',
)
#: Bits of ``ndarray.flags.num`` (numpy's C API: NPY_ARRAY_C_CONTIGUOUS, ..._ALIGNED, ...).
C_CONTIGUOUS, F_CONTIGUOUS, ALIGNED, WRITEABLE = 0x1, 0x2, 0x100, 0x400
#: The flag that each array layout of a signature needs (``A``: any strides).
LAYOUT_FLAGS = {'C': C_CONTIGUOUS, 'F': F_CONTIGUOUS}
#: Python scalar types that numba types as each scalar of a signature.
SCALARS = {'int64': (int, np.int64), 'float64': (float, np.float64),
           'bool': (bool, np.bool_), 'complex128': (complex, np.complex128)}

_LOG = logging.getLogger(__name__)
_LOCK = threading.RLock()
#: qualified name -> Kernel, in definition order.
REGISTRY: dict = {}


class Kernel:
    """A numba kernel that resolves at its first call to its compiled form or its JIT form.

    ``py_func`` is the plain Python function; ``signatures`` the argument types of its
    compiled forms (numba's notation, e.g. ``'f8[:,::1], f8[::1], i8'``); ``readonly``
    names the array arguments it only reads (compiled as read-only, so that a read-only
    array is taken); ``options`` go to ``numba.njit`` (e.g. ``fastmath``; of a kernel with
    types, only ``nogil``).
    """

    def __init__(self, py_func, signatures: tuple, readonly: tuple, options: dict):
        self.py_func = py_func
        self.module, self.name = py_func.__module__, py_func.__name__
        self.qualname = f'{self.module}.{self.name}'
        self.signatures, self.readonly, self.options = signatures, readonly, options
        self.__doc__, self.__name__ = py_func.__doc__, py_func.__name__
        self.route, self.fell_back = None, False
        self._target = self._first_call

    def __call__(self, *args, **kwargs):
        """Run the kernel (resolved at the first call)."""
        return self._target(*args, **kwargs)

    def __reduce__(self):
        return _registered, (self.qualname,)

    def __repr__(self) -> str:
        return f'<kernel {self.qualname} ({self.route or "unresolved"})>'

    def _first_call(self, *args, **kwargs):
        return self.resolve()(*args, **kwargs)

    def resolve(self):
        """Resolve once (see the module docstring); return the function calls go to."""
        with _LOCK:
            if self.route is None:
                compiled = _compiled_call(self)
                self._target = compiled or self.jit()
                self.route = 'aot' if compiled else 'jit'
        return self._target

    def jit(self):
        """Return the numba dispatcher of this kernel (imports numba on first use)."""
        with _LOCK:
            return _jit_namespace(self.module)[self.name]

    def call_jit(self, *args):
        """Call the JIT form: where arguments do not match the compiled types.

        The first such call is logged with the argument that did not match (a fallback on
        a fresh process's path costs it numba's import and set-up, about a second).
        """
        if not self.fell_back:
            self.fell_back = True
            _LOG.info('kernels: %s called with %s: JIT', self.qualname, mismatch(self, args))
        return self.jit()(*args)


def kernel(*signatures: str, readonly: tuple = (), **options):
    """Make a :class:`Kernel` of the decorated function (in place of ``@njit(cache=True)``).

    As in ``@kernel('f8[:,::1], f8[::1]', readonly=('x',), fastmath={'contract'})``: each
    signature string lists the argument types of one compiled form (the return type
    is inferred at build time); none makes the kernel JIT only.
    """
    def wrap(py_func) -> Kernel:
        k = Kernel(py_func, signatures, tuple(readonly), options)
        REGISTRY[k.qualname] = k
        return k
    return wrap


def _registered(qualname: str) -> Kernel:
    """Return the registered kernel ``qualname`` (unpickling), importing its module."""
    importlib.import_module(qualname.rsplit('.', 1)[0])
    return REGISTRY[qualname]


def jit_forced() -> bool:
    """Whether the environment asks for JIT kernels (GESTURE_SYNTH_JIT, NUMBA_DISABLE_JIT)."""
    return any(os.environ.get(v, '0') not in ('', '0') for v in (ENV_JIT, 'NUMBA_DISABLE_JIT'))


# -- JIT forms -----------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _jit_namespace(module: str) -> dict:
    """Return a copy of ``module``'s namespace in which every kernel is a numba dispatcher."""
    import numba
    namespace = dict(vars(sys.modules[module]))
    own = {}
    for value in list(namespace.values()):
        if isinstance(value, Kernel) and value.module == module and value.name not in own:
            own[value.name] = numba.njit(cache=True, **value.options)(
                _rebound(value.py_func, namespace))
    for name, value in list(namespace.items()):
        if isinstance(value, Kernel):
            namespace[name] = own[value.name] if value.module == module else value.jit()
    return namespace


def _rebound(func, namespace: dict):
    """Return a copy of ``func`` whose globals are ``namespace``."""
    copy = types.FunctionType(func.__code__, namespace, func.__name__, func.__defaults__,
                              func.__closure__)
    copy.__qualname__, copy.__doc__ = func.__qualname__, func.__doc__
    copy.__kwdefaults__ = func.__kwdefaults__
    return copy


# -- the compiled forms --------------------------------------------------------------------
def source_hash(k: Kernel) -> str:
    """Return the hash of the sources of ``k``'s module and of the modules of its callees."""
    digest = hashlib.sha256()
    for module in sorted(_kernel_modules(k.module, set())):
        digest.update(module.encode() + b'\0' + _file_hash(sys.modules[module].__file__))
    return digest.hexdigest()


def _kernel_modules(module: str, seen: set) -> set:
    """Return ``module`` and the modules of the kernels it names, transitively."""
    seen.add(module)
    for value in vars(sys.modules[module]).values():
        if isinstance(value, Kernel) and value.module not in seen:
            _kernel_modules(value.module, seen)
    return seen


@functools.lru_cache(maxsize=None)
def _file_hash(path: str) -> bytes:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).digest()


def cpu_fingerprint() -> str:
    """Return a hash of the machine's architecture and CPU features (pycc's 'host')."""
    try:
        text = pathlib.Path('/proc/cpuinfo').read_text()
    except OSError:
        text = ''
    flags = next((line for line in text.splitlines()
                  if line.startswith(('flags', 'Features'))), platform.processor())
    return hashlib.sha256(f'{platform.machine()} {flags}'.encode()).hexdigest()[:16]


def numba_stamp() -> str:
    """Return a hash of the installed numba's version file, found without importing numba.

    A new numba may compile the JIT forms differently: the compiled forms, which the
    fallback must equal bit for bit, are then rebuilt.
    """
    import importlib.util
    spec = importlib.util.find_spec('numba')
    path = pathlib.Path(spec.origin).with_name('_version.py') if spec and spec.origin else None
    return _file_hash(str(path)).hex()[:16] if path and path.is_file() else 'unknown'


def _environment() -> dict:
    """Return what the extension is built for; any difference at run time makes it unused."""
    return {'python': sys.implementation.cache_tag, 'numpy': np.__version__,
            'numba': numba_stamp(), 'cpu': cpu_fingerprint()}


@functools.lru_cache(maxsize=None)
def extension() -> tuple:
    """Return (the extension module, its manifest's kernels), or (None, {}) if unusable."""
    if not MANIFEST.is_file():
        _LOG.info('kernels: no compiled extension (gesture-synth build-kernels): JIT')
        return None, {}
    try:
        manifest = json.loads(MANIFEST.read_text())
        stale = [k for k, v in _environment().items() if manifest.get(k) != v]
        if stale:
            raise ValueError(f'built for another {", ".join(stale)}')
        module = importlib.import_module(EXTENSION)
        if module.build_id() != manifest['build']:
            raise ValueError('the extension and its manifest are of different builds')
        return module, manifest['kernels']
    except (OSError, ImportError, ValueError, KeyError, TypeError, AttributeError) as exc:
        _LOG.warning('kernels: the compiled extension is not used (%s): run gesture-synth '
                     'build-kernels; JIT meanwhile', exc)
        return None, {}


def _compiled_call(k: Kernel):
    """Return the checked call of ``k``'s compiled forms, or None (JIT) if unusable."""
    if not k.signatures or jit_forced():
        return None
    module, kernels = extension()
    entry = kernels.get(k.qualname)
    if (entry is None or entry['source'] != source_hash(k)
            or entry.get('nogil', False) != bool(k.options.get('nogil'))):
        if module is not None:
            _LOG.info('kernels: %s is not in the extension or changed since its build '
                      '(gesture-synth build-kernels): JIT', k.qualname)
        return None
    return checked_call(k, [(getattr(module, e['symbol']), e['args']) for e in entry['exports']])


def _condition(param: str, spec: list, names: dict, form: int = 0) -> str:
    """Return the Python condition that ``param`` matches one compiled argument type.

    ``spec`` is ``[scalar type]`` or ``[dtype, ndim, layout, writeable]``; the objects
    the condition names are added to ``names``, under names of the compiled ``form``.
    """
    if len(spec) == 1:
        names[f'_s{form}_{param}'] = SCALARS[spec[0]]
        return f'type({param}) in _s{form}_{param}'
    dtype, ndim, layout, writeable = spec
    d = f'_d{form}_{param}'
    names[d] = np.dtype(dtype)
    flags = ALIGNED | LAYOUT_FLAGS.get(layout, 0) | (WRITEABLE if writeable else 0)
    return (f'type({param}) is _ndarray and ({param}.dtype is {d} or {param}.dtype == {d}) '
            f'and {param}.ndim == {ndim} and ({param}.flags.num & {flags}) == {flags}')


def mismatch(k: Kernel, args: tuple) -> str:
    """Describe the first argument of ``args`` that no compiled form of ``k`` takes."""
    code = k.py_func.__code__
    params = code.co_varnames[:code.co_argcount]
    exports = extension()[1].get(k.qualname, {}).get('exports', [])
    for i, (p, a) in enumerate(zip(params, args)):
        specs = {tuple(e['args'][i]) for e in exports}
        if not any(_matches(a, s) for s in specs):
            kind = (f'a {a.ndim}-d {a.dtype} array (C order {a.flags.c_contiguous}, '
                    f'writeable {a.flags.writeable}, aligned {a.flags.aligned})'
                    if isinstance(a, np.ndarray) else f'a {type(a).__name__}')
            return f'{p} = {kind}, not one of {sorted(specs)}'
    return 'arguments that match no single compiled form'


def _matches(value, spec: tuple) -> bool:
    """Whether ``value`` matches one argument spec (the generated condition, interpreted)."""
    names = {'_ndarray': np.ndarray}
    return eval(_condition('value', list(spec), names), names, {'value': value})


def checked_call(k: Kernel, exports: list):
    """Return a call of ``k``: its first compiled form that the arguments match, else JIT.

    ``exports`` lists (compiled function, argument specs). Generated source, one condition
    per argument over the closure's constants, so that the check of a call costs a few
    attribute reads per argument (the live chain calls kernels every 25 ms).
    """
    code = k.py_func.__code__
    params = code.co_varnames[:code.co_argcount]
    args = ', '.join(params)
    names = {'_ndarray': np.ndarray, '_jit': k.call_jit}
    body = []
    for i, (function, specs) in enumerate(exports):
        names[f'_aot{i}'] = function
        conds = ' and '.join(_condition(p, s, names, i) for p, s in zip(params, specs))
        body += [f'        if {conds}:', f'            return _aot{i}({args})']
    lines = [f'def make({", ".join(names)}):', f'    def call({args}):', *body,
             f'        return _jit({args})', '    return call']
    scope = {}
    exec(compile('\n'.join(lines), f'<checked call of {k.qualname}>', 'exec'), scope)
    return scope['make'](**names)


# -- building the extension ----------------------------------------------------------------
def build(progress=print) -> pathlib.Path:
    """Compile every kernel with types into the extension beside this module; return its path.

    Written under temporary names and renamed into place, the extension first and its
    manifest last, so that a process never sees a half-written one (a manifest of another
    build is refused by its build id).
    """
    start = time.perf_counter()
    CC = _pycc()
    for module in KERNEL_MODULES:
        importlib.import_module(module)
    compiled = [k for k in REGISTRY.values() if k.signatures]
    progress(f'gesture-synth build-kernels: compiling {len(compiled)} kernels ahead of time '
             f'into {MANIFEST.parent} (about a minute) ...')
    build_id = int.from_bytes(os.urandom(7), 'little')
    cc = CC(EXTENSION.rsplit('.', 1)[1])
    cc.target_cpu, cc.output_dir = 'host', str(MANIFEST.parent)
    final = MANIFEST.parent / cc.output_file
    cc.output_file = f'.{build_id}.part.{cc.output_file}'
    nogil = set()
    manifest = dict(_environment(), build=build_id,
                    kernels={k.qualname: _export(cc, k, nogil) for k in compiled})
    cc.export('build_id', 'i8()')(_constant(build_id))
    try:
        with _nogil(nogil):
            _quiet_compile(cc)
        os.replace(MANIFEST.parent / cc.output_file, final)
    except Exception as exc:            # distutils' CompileError, LinkError, ...
        from gesture_synth.errors import GestureSynthError
        raise GestureSynthError(f'compiling the extension failed ({type(exc).__name__}: '
                                f'{str(exc).strip()[-300:]}); are the Python headers '
                                'installed (python3-dev)? The kernels run JIT-compiled '
                                'meanwhile') from None
    finally:
        (MANIFEST.parent / cc.output_file).unlink(missing_ok=True)
    tmp = MANIFEST.with_name(f'.{build_id}.part.{MANIFEST.name}')
    tmp.write_text(json.dumps(manifest, indent=1) + '\n')
    os.replace(tmp, MANIFEST)
    progress(f'gesture-synth build-kernels: {final.name} built in '
             f'{time.perf_counter() - start:.1f} s')
    return final


def _pycc():
    """Return numba.pycc's CC, or raise a one-line error if pycc or a C compiler is missing."""
    import warnings
    from gesture_synth.errors import GestureSynthError
    if os.environ.get('NUMBA_DISABLE_JIT', '0') not in ('', '0'):
        raise GestureSynthError('NUMBA_DISABLE_JIT is set, and numba then compiles nothing: '
                                'unset it to compile the kernels')
    try:
        with warnings.catch_warnings():             # pycc's pending deprecation
            warnings.simplefilter('ignore')
            from numba.pycc import CC
            from numba.pycc.platform import external_compiler_works
    except ImportError as exc:
        raise GestureSynthError(f'numba.pycc cannot be loaded ({exc}): pip install setuptools; '
                                'the kernels run JIT-compiled meanwhile') from None
    if not external_compiler_works():
        raise GestureSynthError('no working C and C++ compiler (numba.pycc tries both): '
                                'install them, e.g. sudo apt-get install g++; the kernels run '
                                'JIT-compiled meanwhile')
    return CC


def _export(cc, k: Kernel, nogil: set) -> dict:
    """Export each compiled form of ``k`` to ``cc``; return its manifest entry.

    The py_func of a kernel with ``nogil=True`` is added to ``nogil`` (see :func:`_nogil`).
    """
    refused = {key: v for key, v in k.options.items() if key != 'nogil'}
    if refused:         # pycc compiles an exported function with numba's default flags
        raise TypeError(f'{k.qualname}: options {refused} are not compiled ahead of time; '
                        'give it no types (JIT only) or move them to a kernel it calls')
    dispatcher = k.jit()
    if k.options.get('nogil'):
        nogil.add(dispatcher.py_func)
    params = k.py_func.__code__.co_varnames[:k.py_func.__code__.co_argcount]
    exports = []
    for i, text in enumerate(k.signatures):
        args = _arg_types(text, params, k.readonly)
        dispatcher.compile(args)
        restype = dispatcher.overloads[args].signature.return_type
        symbol = f'{k.qualname.replace(".", "_")}_{i}'
        cc.export(symbol, restype(*args))(dispatcher.py_func)
        exports.append({'symbol': symbol, 'args': [_spec(t) for t in args]})
    return {'source': source_hash(k), 'exports': exports, 'nogil': bool(k.options.get('nogil'))}


def _arg_types(text: str, params: tuple, readonly: tuple) -> tuple:
    """Return numba's argument types of a signature string, ``readonly`` arrays read-only."""
    from numba.core import sigutils, types as nt
    args, _ = sigutils.normalize_signature(f'({text},)')
    if len(args) != len(params) or not set(readonly) <= set(params):
        raise TypeError(f'{text!r} (read-only {readonly}) does not fit the arguments {params}')
    return tuple(t.copy(readonly=True) if p in readonly and isinstance(t, nt.Array) else t
                 for t, p in zip(args, params))


def _spec(t) -> list:
    """Return the manifest's check of one argument type (see :func:`_condition`)."""
    from numba.core import types as nt
    if isinstance(t, nt.Array):
        return [str(t.dtype), t.ndim, t.layout, t.mutable]
    if str(t) not in SCALARS:
        raise TypeError(f'no run-time check for the argument type {t}')
    return [str(t)]


@contextlib.contextmanager
def _nogil(functions: set):
    """Make pycc's Python wrappers of ``functions`` release the GIL while they run.

    pycc compiles every exported function with one set of default flags, whose
    ``release_gil`` (``nogil=True`` of ``numba.njit``) is off: its wrapper holds the GIL
    through the call, so that two threads calling compiled kernels take turns (issue 22).
    The flag only changes the wrapper (it saves the thread state after unboxing the
    arguments and restores it before boxing the result), not the compiled function, so
    the result is the JIT form's to the bit. Set here per function, around pycc's calls
    of numba's ``compile_extra``; a function that pycc compiled otherwise (another numba)
    is logged, and ``test/test_pitch_reference.py`` checks that YIN's kernels release it.
    """
    from numba.pycc import compiler
    compile_extra, seen = compiler.compile_extra, set()

    def per_function(typingctx, targetctx, func, args, return_type, flags, *rest, **kwargs):
        if func in functions:
            seen.add(func)
            flags = flags.copy()
            flags.release_gil = True
        return compile_extra(typingctx, targetctx, func, args, return_type, flags, *rest,
                             **kwargs)
    compiler.compile_extra = per_function
    try:
        yield
    finally:
        compiler.compile_extra = compile_extra
    for func in functions - seen:
        _LOG.warning('kernels: pycc compiled %s without numba.core.compiler.compile_extra: '
                     'its compiled form holds the GIL', func.__qualname__)


def _constant(value: int):
    def build_id():
        return value
    return build_id


def _quiet_compile(cc) -> None:
    """Run pycc's compile with its deprecation warning silenced."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        cc.compile()
