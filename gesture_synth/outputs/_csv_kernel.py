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

"""Numba kernel of Python's ``'%.Nf'`` and ``'%d'`` of float64 values, for the CSV rows.

``'%.6f' % x`` prints x rounded to 6 decimals, correctly: the exact binary value of x,
rounded to the nearest multiple of 10^-6, an exact tie to the even one (``dtoa`` mode 3),
a sign whenever x's sign bit is set (``-0.000000``). For x = m * 2^e (m < 2^53) with
e < 0 that is the integer m * 10^N / 2^-e rounded half to even: a 64 x 64-bit product and
a shift of at most 128 bits, exact in integer arithmetic; for e >= 0, x is an integer.
``'%d' % x`` prints int(x), x truncated towards zero. The kernel prints the values that
fit these 64-bit forms (finite, |x| * 10^N < 2^64, ``%d``: |x| < 2^63) and reports any
other, for which the caller prints the rows with ``%`` itself (``test/test_csv_text.py``
holds the text to ``%``'s).
"""

import numpy as np

from gesture_synth.kernels import kernel

#: Longest text of a value that the kernel prints: sign, 20 digits, point.
MAX_FIXED = 22

_U = np.uint64
_M32, _S32, _ONE, _TEN = _U(0xFFFFFFFF), _U(32), _U(1), _U(10)


@kernel()
def _umul128(a, b):
    """Return (high, low) 64-bit words of a * b (uint64)."""
    a_lo, a_hi, b_lo, b_hi = a & _M32, a >> _S32, b & _M32, b >> _S32
    b00, b01, b10, b11 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    mid = b10 + (b00 >> _S32)
    mid2 = b01 + (mid & _M32)
    return b11 + (mid >> _S32) + (mid2 >> _S32), (mid2 << _S32) | (b00 & _M32)


@kernel()
def _write_uint(v, out, p):
    """Write the decimal digits of v (uint64) into ``out`` from p; return the end index."""
    n = 1
    power = _TEN
    while n < 20 and v >= power:
        power *= _TEN
        n += 1
    for t in range(n - 1, -1, -1):
        out[p + t] = 48 + np.int64(v % _TEN)
        v //= _TEN
    return p + n


@kernel()
def write_fixed(bits, decimals, out, p):
    """Write ``'%.{decimals}f'`` of a float64 (bit pattern ``bits``) into ``out`` from p.

    Return the end index, or -1 (nothing meaningful written) for a value outside the
    kernel's range. ``decimals`` < 0 writes ``'%d'`` instead.
    """
    ieee_e = np.int64((bits >> _U(52)) & _U(0x7FF))
    if ieee_e == 0x7FF:
        return -1                                       # inf, nan
    m = bits & _U((1 << 52) - 1)
    if ieee_e == 0:
        e = -1074
    else:
        m |= _U(1 << 52)
        e = ieee_e - 1075
    negative = (bits >> _U(63)) != _U(0)
    if decimals < 0:                                    # '%d': int(x)
        if e >= 11:                                     # |x| >= 2^63
            return -1
        v = m << _U(e) if e >= 0 else (m >> _U(-e) if e > -64 else _U(0))
        if negative and v != _U(0):
            out[p] = 45
            p += 1
        return _write_uint(v, out, p)
    scale = _U(1)
    for _ in range(decimals):
        scale *= _TEN
    if e >= 0:                                          # an integer: x * 10^N exactly
        if e >= 11:
            return -1
        hi, lo = _umul128(m << _U(e), scale)
        if hi != _U(0):
            return -1
        v = lo
    else:
        hi, lo = _umul128(m, scale)                     # X = m * 10^N < 2^117
        s = -e                                          # v = X / 2^s, rounded
        if s >= 128:
            v = _U(0)                                   # X < 2^(s - 1): rounds to 0
        else:
            if s < 64:                                  # q = X >> s, r = X mod 2^s
                if hi >> _U(s) != _U(0):
                    return -1
                v = (lo >> _U(s)) | (hi << _U(64 - s))
                r_hi, r_lo = _U(0), lo & ((_ONE << _U(s)) - _ONE)
                h_hi, h_lo = _U(0), _ONE << _U(s - 1)   # half = 2^(s - 1)
            elif s == 64:
                v, r_hi, r_lo, h_hi, h_lo = hi, _U(0), lo, _U(0), _ONE << _U(63)
            else:
                v = hi >> _U(s - 64)
                r_hi, r_lo = hi & ((_ONE << _U(s - 64)) - _ONE), lo
                h_hi, h_lo = _ONE << _U(s - 65), _U(0)
            if v == _U(0xFFFFFFFFFFFFFFFF):
                return -1
            if r_hi > h_hi or (r_hi == h_hi and r_lo > h_lo):
                v += _ONE
            elif r_hi == h_hi and r_lo == h_lo:
                v += v & _ONE                           # an exact half: to the even one
    if negative:
        out[p] = 45
        p += 1
    if decimals == 0:
        return _write_uint(v, out, p)
    whole = v // scale
    p = _write_uint(whole, out, p)
    out[p] = 46
    frac = v - whole * scale
    for t in range(decimals, 0, -1):
        out[p + t] = 48 + np.int64(frac % _TEN)
        frac //= _TEN
    return p + decimals + 1


@kernel('u8[:,::1], i8[::1], u1[::1], u1[::1]', readonly=('values', 'decimals', 'end'))
def fixed_lines(values, decimals, end, out):
    """Write rows of ``'%.{decimals[c]}f'`` (``'%d'`` where < 0) joined by commas.

    ``values`` [shape=(n, c)] holds float64 bit patterns; each row ends with ``end``.
    Return the length written into ``out`` (at least n * (c * (MAX_FIXED + 1) +
    len(end)) bytes), or -1 if a value is outside the kernel's range (see the module).
    """
    n, c = values.shape
    p = 0
    for r in range(n):
        for j in range(c):
            if j:
                out[p] = 44
                p += 1
            p = write_fixed(values[r, j], decimals[j], out, p)
            if p < 0:
                return -1
        for k in range(len(end)):
            out[p] = end[k]
            p += 1
    return p
