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

"""Outputs complete or absent: every file a command writes appears whole, or not at all.

:func:`atomic_outputs` checks every requested output of a run before anything is written,
hands out a temporary path beside each (in the same folder, so the final rename is atomic),
and renames them all onto their targets only once the whole run has succeeded; on any
failure the temporaries are removed and no output of the run is left behind.

Only regular files (or paths that do not exist yet) are replaced: a rename onto a device
node such as ``/dev/null`` run as root would swap the device for a regular file, so any
other kind of target (device, directory, FIFO, socket) is refused with a one-line
:class:`~gesture_synth.errors.OutputError` naming the path and what would work.
"""

import contextlib
import os
import pathlib
import secrets
import shutil
import stat

from gesture_synth.errors import OutputError

#: Kinds of non-regular files, named in the refusal message.
_KINDS = ((stat.S_ISDIR, 'a directory'), (stat.S_ISCHR, 'a character device'),
          (stat.S_ISBLK, 'a block device'), (stat.S_ISFIFO, 'a FIFO'),
          (stat.S_ISSOCK, 'a socket'))


def _kind(mode: int) -> str:
    """Name the kind of a non-regular file from its st_mode."""
    return next((name for test, name in _KINDS if test(mode)), 'not a regular file')


def check_target(path, *, directory: bool = False) -> pathlib.Path:
    """Return the real path that writing ``path`` replaces, or raise OutputError.

    A file target must be a regular file or not exist yet (a symlink is followed, so the
    file it points to is replaced, not the link); a directory target (``directory=True``,
    e.g. a rosbag2 folder) must not exist. Either way its folder must exist.
    """
    given = pathlib.Path(path)
    real = pathlib.Path(os.path.realpath(given))
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f'cannot write {given}: {exc.strerror}; choose another path') from None
    if st is not None and directory:
        raise OutputError(f'{given} exists already and a new folder is written there: remove '
                          'it or choose another path')
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(f'{given} is {_kind(st.st_mode)}, not a regular file, and only '
                          'regular files are replaced: give the path of a new or regular file')
    if not real.parent.is_dir():
        raise OutputError(f'cannot write {given}: the folder {given.parent} does not exist; '
                          'create it first (mkdir -p) or choose another path')
    return real


def _temporary(real: pathlib.Path, directory: bool) -> pathlib.Path:
    """Create and return a temporary beside ``real`` whose name ends in real's name.

    Keeping the name (and so the extension) lets writers that pick a format by extension
    (ffmpeg, matplotlib, PIL) work on the temporary. A directory target gets a fresh
    hidden folder holding a not yet existing path of the target's name.
    """
    tmp = real.with_name(f'.{secrets.token_hex(4)}.part.{real.name}')
    if directory:
        tmp.mkdir(mode=0o700)
        return tmp / real.name
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    return tmp


class _Output:
    """One requested output: the path given, the real target and its temporary."""

    def __init__(self, given, directory: bool):
        self.given, self.directory = pathlib.Path(given), directory
        self.real = check_target(given, directory=directory)
        self.tmp = None

    def reserve(self) -> None:
        """Create the temporary, turning any OS refusal (/proc, read-only) into one line."""
        try:
            self.tmp = _temporary(self.real, self.directory)
        except OSError as exc:
            raise OutputError(f'cannot write {self.given}: {exc.strerror} in '
                              f'{self.real.parent}; choose a path in a writable folder') from None

    def commit(self) -> None:
        """Rename the finished temporary onto the target (still a regular file or absent)."""
        check_target(self.given, directory=self.directory)
        try:
            if self.directory:
                os.rename(self.tmp, self.real)
                os.rmdir(self.tmp.parent)
            else:
                os.replace(self.tmp, self.real)
        except OSError as exc:
            raise OutputError(f'cannot write {self.given}: {exc.strerror}; nothing of this run '
                              'was kept, try again or choose another path') from None

    def discard(self) -> None:
        """Remove the temporary (and, for a folder, the hidden folder holding it)."""
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                if self.directory:
                    shutil.rmtree(self.tmp.parent)
                else:
                    self.tmp.unlink()

    def undo(self) -> None:
        """Remove the output already renamed onto the target in this run."""
        with contextlib.suppress(OSError):
            if self.directory:
                shutil.rmtree(self.real)
            else:
                self.real.unlink()


@contextlib.contextmanager
def atomic_outputs(*paths, directories=()):
    """Check every output, yield their temporary paths, rename them all at the end.

    Parameters
    ----------
    *paths : str, os.PathLike or None
        File outputs; None (an option not given) and ``'-'`` (standard output) are passed
        through as they are.
    directories : iterable of str or os.PathLike
        Folder outputs (must not exist), yielded after the files.

    Yields
    ------
    list
        One temporary path (or the None / ``'-'``) per output, in order: write there.
        When the block ends normally every temporary is renamed onto its target; when it
        raises, or a rename fails, every temporary and every output already renamed in
        this run are removed.
    """
    items = [(p, False) for p in paths] + [(p, True) for p in directories]
    outputs = [None if p is None or str(p) == '-' else _Output(p, d) for p, d in items]
    real = [o for o in outputs if o is not None]
    if len({o.real for o in real}) < len(real):
        raise OutputError('the same file is given for two outputs: give each its own path')
    done = []
    try:
        for o in real:
            o.reserve()
        yield [p if o is None else o.tmp for (p, _), o in zip(items, outputs)]
        for o in real:
            o.commit()
            done.append(o)
    except BaseException:
        for o in real:
            o.discard()
        for o in done:
            o.undo()
        raise


def write_text(path, text: str) -> pathlib.Path:
    """Write a text file complete or not at all (through :func:`atomic_outputs`)."""
    with atomic_outputs(path) as (tmp,):
        pathlib.Path(tmp).write_text(text)
    return pathlib.Path(path)
