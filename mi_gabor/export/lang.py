"""The two shading languages the exporter writes, as one set of helpers.

Every kernel piece (:mod:`.common`, :mod:`.impulses`, each kind's module, :mod:`.shader`)
is written once, as Python that formats text through a :class:`Language`: the types,
literals and 32-bit unsigned arithmetic differ, the algorithm does not.

- GLSL ES 3.00 has ``uint``: multiplication and addition wrap modulo 2^32, ``>>`` is a
  logical shift, ``uintBitsToFloat`` reinterprets bits.
- OSL has only signed 32-bit ``int``: addition and multiplication wrap the same (two's
  complement: the low 32 bits of a product do not depend on the sign), a constant above
  2^31 - 1 is written as its negative twin, ``>>`` sign-extends and is masked into a
  logical shift, the sign bit is ``x < 0``, and with no bit casts a float is built by
  exact arithmetic (a 23-bit mantissa times 2^-23, a power of two by products).
"""

from __future__ import annotations

import math

import numpy as np


def f32(value: float) -> float:
    """``value`` rounded to float32, as a Python float (what Dr.Jit makes of a Python
    float constant in float32 arithmetic)."""
    return float(np.float32(value))


class Language:
    """Formatting of one shading language (see the subclasses)."""

    #: Name used in messages and in the registry of kinds.
    name = ""
    #: The types of a 32-bit word and of a truth value.
    uint = ""
    bool = ""

    def f(self, value: float) -> str:
        """A float32 literal that parses back to exactly ``f32(value)``: the shortest
        float64 text of the float32 value (unambiguous in any parser that rounds a
        decimal to float32, even through float64)."""
        v = f32(value)
        if not math.isfinite(v):
            raise ValueError(f"not a finite float32: {value!r}")
        text = repr(v)
        return text if ("." in text or "e" in text) else text + ".0"

    def u(self, value: int) -> str:
        """An unsigned 32-bit literal."""
        raise NotImplementedError

    def shr(self, x: str, n: int) -> str:
        """Logical right shift of a 32-bit word by a constant ``n`` in [1, 31]."""
        raise NotImplementedError

    def sign_set(self, x: str) -> str:
        """A bool: bit 31 of the word ``x`` is set."""
        raise NotImplementedError

    def to_float(self, x: str) -> str:
        """A word below 2^24 as a float (exact)."""
        raise NotImplementedError

    def int_to_word(self, x: str) -> str:
        """A signed int as the word of the same bits."""
        raise NotImplementedError

    def to_int(self, x: str) -> str:
        """A float to int, rounded towards zero."""
        raise NotImplementedError

    def int_to_float(self, x: str) -> str:
        """A signed int as a float (exact below 2^24 in magnitude)."""
        raise NotImplementedError

    def mantissa_float(self, x: str) -> str:
        """``1 + (x >> 9) 2^-23``: the float in [1, 2) whose mantissa is the top 23 bits
        of ``x`` (``reinterpret((x >> 9) | 0x3F800000)``)."""
        raise NotImplementedError

    def scale_pow2(self, p: str, n: str) -> str:
        """``p 2^n`` exactly, for an int ``n`` in [-126, 0] and a normal float ``p``."""
        raise NotImplementedError

    def round_even(self, x: str) -> str:
        """Round to the nearest integer (Dr.Jit rounds half to even)."""
        raise NotImplementedError

    def float_array(self, name: str, values) -> str:
        """A constant array of float32 literals (a declaration statement)."""
        raise NotImplementedError

    def word_array(self, name: str, values) -> str:
        """A constant array of 32-bit words (a declaration statement)."""
        raise NotImplementedError


class GLSL(Language):
    """GLSL ES 3.00 (WebGL2)."""

    name = "glsl"
    uint = "uint"
    bool = "bool"

    def u(self, value: int) -> str:
        return f"0x{int(value) & 0xFFFFFFFF:08X}u"

    def shr(self, x: str, n: int) -> str:
        return f"(({x}) >> {int(n)}u)"

    def sign_set(self, x: str) -> str:
        return f"((({x}) & 0x80000000u) != 0u)"

    def to_float(self, x: str) -> str:
        return f"float({x})"

    def int_to_word(self, x: str) -> str:
        return f"uint({x})"

    def to_int(self, x: str) -> str:
        return f"int({x})"

    def int_to_float(self, x: str) -> str:
        return f"float({x})"

    def mantissa_float(self, x: str) -> str:
        return f"uintBitsToFloat((({x}) >> 9u) | 0x3F800000u)"

    def scale_pow2(self, p: str, n: str) -> str:
        # Adding n to the exponent field: what Dr.Jit's _exp2 does to the bits.
        return f"intBitsToFloat(floatBitsToInt({p}) + (({n}) << 23))"

    def round_even(self, x: str) -> str:
        return f"roundEven({x})"

    def float_array(self, name: str, values) -> str:
        vals = ", ".join(self.f(v) for v in values)
        return f"const float {name}[{len(values)}] = float[{len(values)}]({vals});"

    def word_array(self, name: str, values) -> str:
        vals = ", ".join(self.u(v) for v in values)
        return f"const uint {name}[{len(values)}] = uint[{len(values)}]({vals});"


class OSL(Language):
    """Open Shading Language (Blender Cycles' Script node)."""

    name = "osl"
    uint = "int"
    bool = "int"

    def u(self, value: int) -> str:
        v = int(value) & 0xFFFFFFFF
        if v >= 1 << 31:
            v -= 1 << 32
        # -2^31 cannot be written as a literal (2^31 overflows before the minus).
        return "(-2147483647 - 1)" if v == -(1 << 31) else (f"({v})" if v < 0 else str(v))

    def shr(self, x: str, n: int) -> str:
        n = int(n)
        return f"((({x}) >> {n}) & {(1 << (32 - n)) - 1})"

    def sign_set(self, x: str) -> str:
        return f"(({x}) < 0)"

    def to_float(self, x: str) -> str:
        return f"((float)({x}))"

    def int_to_word(self, x: str) -> str:
        return f"({x})"

    def to_int(self, x: str) -> str:
        return f"((int)({x}))"

    def int_to_float(self, x: str) -> str:
        return f"((float)({x}))"

    def mantissa_float(self, x: str) -> str:
        return f"(1.0 + (float){self.shr(x, 9)} * {self.f(2.0**-23)})"

    def scale_pow2(self, p: str, n: str) -> str:
        return f"({p} * mg_pow2({n}))"

    def round_even(self, x: str) -> str:
        # OSL's round() rounds half away from zero; the two differ at exact halves only,
        # where both of the callers' polynomials are valid (t = +1/2 or -1/2).
        return f"round({x})"

    def float_array(self, name: str, values) -> str:
        vals = ", ".join(self.f(v) for v in values)
        return f"float {name}[{len(values)}] = {{{vals}}};"

    def word_array(self, name: str, values) -> str:
        vals = ", ".join(self.u(v) for v in values)
        return f"int {name}[{len(values)}] = {{{vals}}};"


LANGUAGES = {"glsl": GLSL(), "osl": OSL()}
