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

"""The command line of a TTS engine, as a template that keeps the text data.

A template such as ``pico2wave -w {wav} {text}`` is split like a shell line (no shell ever
runs it) and checked once, when the engine is made: fields are the plain names ``{text}``,
``{wav}`` and ``{voice}`` (no attribute or index access, no conversion, no format spec);
the program itself is fixed; ``{text}`` is a word of its own or the value of an option
(``--text={text}``), never a piece of a longer word, which could be a shell script
(``sh -c "say {text}"``). Where ``{text}`` is a word before a ``--`` (or with no ``--``), a
text that begins with ``-`` is given one leading space, which the engines' option parsers
do not read as an option and their text front ends skip: ``-f/etc/hostname`` is spoken
literally, not read as "speak the file /etc/hostname".
"""

import re
import shlex
import string
from typing import List, Tuple

from gesture_synth.errors import ParameterError

#: The fields a template may use.
FIELDS = ('text', 'wav', 'voice')
#: A fixed option before ``{text}`` in one word: ``--text=``, ``-t``.
_OPTION = re.compile(r'-{1,2}[A-Za-z0-9][A-Za-z0-9_.-]*=?')
_HOW = ('use the fields {text}, {wav} and {voice} as they are, e.g. '
        '"pico2wave -w {wav} {text}", or leave {text} out: the text then goes to stdin')


def _pieces(word: str, template: str) -> List[Tuple[str, str]]:
    """Return a word as (literal, field) pairs (field '' for none); check every field."""
    try:
        parsed = list(string.Formatter().parse(word))
    except ValueError as exc:
        raise ParameterError(f'TTS command {template!r} does not parse ({exc}); '
                             f'{_HOW}.') from None
    out = []
    for literal, field, spec, conversion in parsed:
        if field is not None and (field not in FIELDS or spec or conversion):
            shown = '{' + field + ('!' + conversion if conversion else '') + \
                (':' + spec if spec else '') + '}'
            raise ParameterError(f'TTS command field {shown} is not allowed: {_HOW}.')
        out.append((literal, field or ''))
    return out


class CommandTemplate:
    """A checked TTS command template; :meth:`fill` gives the argument list of one call."""

    def __init__(self, template: str):
        try:
            words = shlex.split(template)
        except ValueError as exc:
            raise ParameterError(f'TTS command {template!r} does not parse: {exc}.') from None
        if not words:
            raise ParameterError('The TTS command is empty; e.g. "pico2wave -w {wav} {text}".')
        self.words = [_pieces(w, template) for w in words]
        if any(field for _, field in self.words[0]):
            raise ParameterError(f'TTS command {template!r}: the program {words[0]!r} must '
                                 'be fixed, with no field in it.')
        fields = [f for pieces in self.words for _, f in pieces if f]
        self.uses_text, self.uses_wav, self.uses_voice = (f in fields for f in FIELDS)
        end_of_options = words.index('--') if '--' in words else len(words)
        self._guarded = set()                  # word indices where a leading '-' is spaced
        for k, pieces in enumerate(self.words):
            if not any(f == 'text' for _, f in pieces):
                continue
            whole = [p for p in pieces if p != ('', '')] == [('', 'text')]
            option = len(pieces) == 1 and _OPTION.fullmatch(pieces[0][0])
            if not (whole or option):
                raise ParameterError(f'TTS command {template!r}: {{text}} must be a word of '
                                     'its own or an option value (--text={text}), not part '
                                     f'of {words[k]!r}; or leave it out (text on stdin).')
            if whole and k < end_of_options:
                self._guarded.add(k)
        self.program = words[0]

    def fill(self, text: str, wav: str, voice: str) -> List[str]:
        """Return the argument list with the fields filled (text as data, never an option)."""
        values = {'text': text, 'wav': wav, 'voice': voice}
        out = []
        for k, pieces in enumerate(self.words):
            word = ''.join(lit + (values[f] if f else '') for lit, f in pieces)
            if k in self._guarded and word.startswith('-'):
                word = ' ' + word
            out.append(word)
        return out
