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

"""Numba kernel of Python's ``repr`` of a float64, for the MOTION lines of a BVH file.

``repr(x)`` prints the shortest decimal that reads back as x (of several, the nearest to
x; an exact tie, the even one), by David Gay's ``dtoa`` with big-integer arithmetic: about
0.7 us a value, 1.0 s of the offline hour's BVH text (issue 22). The same digits come out
of Ulf Adams's Ryu algorithm ("Ryu: fast float-to-string conversion", PLDI 2018) in 64-bit
integer arithmetic alone: x = m2 * 2^e2 is scaled by a power of ten held as a 128-bit
fixed-point factor (the tables below, made exactly with Python's integers), which gives
the decimal bounds of x's rounding interval; digits are dropped while the bounds still
differ, and the last kept one is rounded (ties to even when the dropped part is exactly a
half). The digits are then laid out as ``float.__repr__`` does (``PyOS_double_to_string``
with mode 'r' and ``Py_DTSF_ADD_DOT_0``): positional from 1e-4 up to 1e16, ``.0`` after an
integral value, otherwise ``d.ddde+XX`` with at least two exponent digits; ``-0.0``,
``inf``, ``-inf`` and ``nan`` (whatever its sign) as Python prints them.

``test/test_bvh_text.py`` checks the text against ``repr`` itself on millions of random
doubles of every magnitude and on the edge cases (powers of two and ten, subnormals,
shortest decimals and their neighbours, exact ties).
"""

import functools

import numpy as np

from gesture_synth.kernels import kernel

#: Bits of the 128-bit factors: 5^-q scaled to POW5_INV_BITS + ceil(log2 5^q) - 1 bits
#: (rounded up), 5^i to POW5_BITS bits (rounded down), as in the Ryu paper's tables.
POW5_INV_BITS, POW5_BITS = 122, 121
#: Longest text of a float64's repr ('-2.2250738585072014e-308').
MAX_REPR = 24

_U = np.uint64
_M32, _S32, _ONE, _TEN, _E8 = _U(0xFFFFFFFF), _U(32), _U(1), _U(10), _U(10 ** 8)
_MANT = _U((1 << 52) - 1)
_HIDDEN = _U(1 << 52)


def _split(v: int) -> tuple:
    return v & 0xFFFFFFFFFFFFFFFF, v >> 64


@functools.lru_cache(maxsize=None)
def tables() -> tuple:
    """Return (pow5_inv [342, 2], pow5 [326, 2]): the factors as (low, high) 64-bit words.

    Made once, at the first call (4 ms), read-only.
    """
    inv, pos, power = [], [], 1
    for e in range(342):                    # power = 5^e
        bits = max(1, power.bit_length())   # = ceil(log2 5^e) for e >= 1, 1 for e = 0
        inv.append(_split((1 << (bits - 1 + POW5_INV_BITS)) // power + 1))
        if e < 326:
            shift = bits - POW5_BITS
            pos.append(_split(power >> shift if shift >= 0 else power << -shift))
        power *= 5
    inv, pos = np.array(inv, dtype=np.uint64), np.array(pos, dtype=np.uint64)
    inv.flags.writeable = pos.flags.writeable = False
    return inv, pos


@kernel()
def _mul_shift(m, lo, hi, j):
    """Return (m * (hi * 2^64 + lo)) >> j, m < 2^56, 64 < j < 128 (all uint64 but j)."""
    m_lo, m_hi = m & _M32, m >> _S32
    # high word of m * lo
    b00, b10 = m_lo * (lo & _M32), m_hi * (lo & _M32)
    b01, b11 = m_lo * (lo >> _S32), m_hi * (lo >> _S32)
    mid = b10 + (b00 >> _S32)
    mid2 = b01 + (mid & _M32)
    hi0 = b11 + (mid >> _S32) + (mid2 >> _S32)
    # m * hi, both words
    c00, c10 = m_lo * (hi & _M32), m_hi * (hi & _M32)
    c01, c11 = m_lo * (hi >> _S32), m_hi * (hi >> _S32)
    mid = c10 + (c00 >> _S32)
    mid2 = c01 + (mid & _M32)
    hi1 = c11 + (mid >> _S32) + (mid2 >> _S32)
    lo1 = (mid2 << _S32) | (c00 & _M32)
    total = lo1 + hi0
    if total < lo1:
        hi1 += _ONE
    s = _U(j - 64)
    return (hi1 << (_U(64) - s)) | (total >> s)


@kernel()
def _pow5_factor_at_least(value, p):
    """Return whether 5^p divides value (uint64 > 0)."""
    count = 0
    five = _U(5)
    while count < p:
        if value % five != _U(0):
            return False
        value //= five
        count += 1
    return True


@kernel()
def shortest(bits, pow5_inv, pow5):
    """Return (digits, exponent) of the shortest decimal of a finite, nonzero float64.

    ``bits`` is the float's uint64 pattern (sign ignored); the decimal is digits * 10^exponent,
    digits without trailing zeros.
    """
    ieee_m = bits & _MANT
    ieee_e = np.int64((bits >> _U(52)) & _U(0x7FF))
    if ieee_e == 0:
        e2 = 1 - 1023 - 52 - 2
        m2 = ieee_m
    else:
        e2 = ieee_e - 1023 - 52 - 2
        m2 = _HIDDEN | ieee_m
    even = (m2 & _ONE) == _U(0)
    mv = _U(4) * m2
    mm_shift = _U(1) if (ieee_m != _U(0) or ieee_e <= 1) else _U(0)
    vm_zeros = False
    vr_zeros = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)        # floor(log10 2^e2), less 1
        e10 = q
        k = POW5_INV_BITS + (((q * 1217359) >> 19) + 1) - 1
        i = -e2 + q + k
        lo, hi = pow5_inv[q, 0], pow5_inv[q, 1]
        vr = _mul_shift(mv, lo, hi, i)
        vp = _mul_shift(mv + _U(2), lo, hi, i)
        vm = _mul_shift(mv - _ONE - mm_shift, lo, hi, i)
        if q <= 21:
            if mv % _U(5) == _U(0):
                vr_zeros = _pow5_factor_at_least(mv, q)
            elif even:
                vm_zeros = _pow5_factor_at_least(mv - _ONE - mm_shift, q)
            elif _pow5_factor_at_least(mv + _U(2), q):
                vp -= _ONE
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)     # floor(log10 5^-e2), less 1
        e10 = q + e2
        i = -e2 - q
        k = (((i * 1217359) >> 19) + 1) - POW5_BITS
        j = q - k
        lo, hi = pow5[i, 0], pow5[i, 1]
        vr = _mul_shift(mv, lo, hi, j)
        vp = _mul_shift(mv + _U(2), lo, hi, j)
        vm = _mul_shift(mv - _ONE - mm_shift, lo, hi, j)
        if q <= 1:
            vr_zeros = True                 # mv = 4 m2 has two trailing zero bits
            if even:
                vm_zeros = mm_shift == _U(1)
            else:
                vp -= _ONE
        elif q < 63:
            vr_zeros = (mv & ((_ONE << _U(q)) - _ONE)) == _U(0)
    removed = 0
    last = _U(0)
    if vm_zeros or vr_zeros:
        while vp // _TEN > vm // _TEN:
            vm_zeros = vm_zeros and vm % _TEN == _U(0)
            vr_zeros = vr_zeros and last == _U(0)
            last = vr % _TEN
            vr //= _TEN
            vp //= _TEN
            vm //= _TEN
            removed += 1
        if vm_zeros:
            while vm % _TEN == _U(0):
                vr_zeros = vr_zeros and last == _U(0)
                last = vr % _TEN
                vr //= _TEN
                vp //= _TEN
                vm //= _TEN
                removed += 1
        if vr_zeros and last == _U(5) and vr % _U(2) == _U(0):
            last = _U(4)                    # an exact half: to the even digit
        up = (vr == vm and (not even or not vm_zeros)) or last >= _U(5)
    else:
        if vp // _U(100) > vm // _U(100):   # two digits at once (most values drop 2 or 3)
            last = (vr % _U(100)) // _TEN
            vr //= _U(100)
            vp //= _U(100)
            vm //= _U(100)
            removed += 2
        while vp // _TEN > vm // _TEN:
            last = vr % _TEN
            vr //= _TEN
            vp //= _TEN
            vm //= _TEN
            removed += 1
        up = vr == vm or last >= _U(5)
    digits = vr + _ONE if up else vr
    exponent = e10 + removed
    while digits % _TEN == _U(0):
        digits //= _TEN
        exponent += 1
    return digits, exponent


@kernel()
def write_repr(bits, out, p, pow5_inv, pow5):
    """Write ``repr`` of a float64 into ``out`` (ASCII) from index p; return the end index.

    ``bits`` is the float's bit pattern (uint64).
    """
    magnitude = bits & _U(0x7FFFFFFFFFFFFFFF)
    if magnitude > _U(0x7FF0000000000000):
        out[p], out[p + 1], out[p + 2] = 110, 97, 110                   # nan
        return p + 3
    out[p] = 45                         # '-', kept if negative (no branch on the sign)
    p += np.int64(bits >> _U(63))
    if magnitude == _U(0):
        out[p], out[p + 1], out[p + 2] = 48, 46, 48                     # 0.0
        return p + 3
    if magnitude == _U(0x7FF0000000000000):
        out[p], out[p + 1], out[p + 2] = 105, 110, 102                  # inf
        return p + 3
    digits, exponent = shortest(bits, pow5_inv, pow5)
    n = 1                               # digits < 10^17; no branch on the length
    power = _TEN
    for _ in range(16):
        n += digits >= power
        power *= _TEN
    point = n + exponent                # x = 0.d1d2...dn * 10^point
    if point <= -4 or point > 16:       # d1.d2...dne+XX
        base, split, end = p, 1, p + n + (1 if n > 1 else 0)
    elif point <= 0:                    # 0.00d1d2...dn
        out[p], out[p + 1] = 48, 46
        for z in range(p + 2, p + 2 - point):
            out[z] = 48
        base, split, end = p + 2 - point, n, p + 2 - point + n
    elif point < n:                     # d1..dk.dk+1...dn
        base, split, end = p, point, p + n + 1
    else:                               # d1...dn00.0
        for z in range(p + n, p + point):
            out[z] = 48
        out[p + point], out[p + point + 1] = 46, 48
        base, split, end = p, n, p + point + 2
    v = digits
    t = n - 1
    if n > 8:                           # the last 8 digits apart: two shorter division chains
        high = v // _E8
        low = v - high * _E8
        for _ in range(8):
            out[base + t + (1 if t >= split else 0)] = 48 + np.int64(low % _TEN)
            low //= _TEN
            t -= 1
        v = high
    while t >= 0:
        out[base + t + (1 if t >= split else 0)] = 48 + np.int64(v % _TEN)
        v //= _TEN
        t -= 1
    if split < n:
        out[base + split] = 46                                          # .
    if point <= -4 or point > 16:
        e = point - 1
        out[end] = 101                                                  # e
        out[end + 1] = 45 if e < 0 else 43
        e = -e if e < 0 else e
        end += 2
        if e >= 100:
            out[end] = 48 + e // 100
            end += 1
        out[end], out[end + 1] = 48 + (e // 10) % 10, 48 + e % 10
        end += 2
    return end


@kernel('u8[:,::1], u1[::1], i8[::1], u1[::1], u8[:,::1], u8[:,::1]',
        readonly=('values', 'text', 'cuts', 'pow5_inv', 'pow5'))
def repr_lines(values, text, cuts, out, pow5_inv, pow5):
    """Write one line per row of ``values`` [shape=(n, m)] into ``out``; return its length.

    ``values`` holds the float64 values' bit patterns (``frames.view(np.uint64)``).
    A line is text[cuts[0]:cuts[1]], repr(values[r, 0]), text[cuts[1]:cuts[2]], ...,
    repr(values[r, m-1]), text[cuts[m]:cuts[m+1]] (the literal pieces between the values,
    newline included). ``out`` holds at least n * (len(text) + m * MAX_REPR) bytes.
    """
    n, m = values.shape
    p = 0
    for r in range(n):
        for c in range(m + 1):
            a, b = cuts[c], cuts[c + 1]
            if b - a > 16:                  # a long piece (the held channels) as one copy
                out[p:p + b - a] = text[a:b]
                p += b - a
            else:
                for s in range(a, b):
                    out[p] = text[s]
                    p += 1
            if c < m:
                p = write_repr(values[r, c], out, p, pow5_inv, pow5)
    return p
