"""Shader functions every noise kind uses: the hashes, the impulse generator, and the
evaluator's polynomial ``2^x`` and ``cos(2 pi u)`` (:mod:`mi_gabor.noise`), with its
coefficients and the same sequence of operations (an FMA is written ``a * b + c``: GLSL
ES 3.00 has no ``fma``, so a compiler may or may not fuse it; one rounding apart)."""

from __future__ import annotations

from . import constants as ev
from .kinds import Context


def _horner(lang, var: str, coeffs, x: str) -> list[str]:
    """``p = c[-1] x + c[-2]``, then ``p = p x + c`` down to c[0] (Dr.Jit's FMA chain)."""
    c = list(coeffs)
    lines = [f"float {var} = {x} * {lang.f(c[-1])} + {lang.f(c[-2])};"]
    for v in c[-3::-1]:
        lines.append(f"{var} = {var} * {x} + {lang.f(v)};")
    return lines


def add_math(ctx: Context) -> None:
    """Add ``mg_hash``, ``mg_mix``, ``mg_lcg``, ``mg_exp2``, ``mg_exp2_neg`` and
    ``mg_cos_2pi`` (and OSL's ``mg_pow2``) to the file."""
    L = ctx.lang
    ctx.helper("hash", lambda: ev.hash_functions(L))
    if L.name == "osl":
        def pow2() -> str:
            # 2^n for n in [-126, 0], exactly: a product of exact powers of two by the
            # bits of -n (OSL has no bit casts).
            lines = ["float mg_pow2(int n) {", "    int m = -n;", "    float r = 1.0;"]
            for b in range(7):
                lines.append(f"    if ((m & {1 << b}) != 0) r *= {L.f(2.0 ** -(1 << b))};")
            lines += ["    return r;", "}"]
            return "\n".join(lines) + "\n"

        ctx.helper("pow2", pow2)

    def exp2() -> str:
        body = [f"float n = {L.round_even('x')};", "float t = x - n;",
                *_horner(L, "p", ev.EXP2_C, "t"), f"return {L.scale_pow2('p', L.to_int('n'))};"]
        return "float mg_exp2(float x) {\n" + "".join(f"    {b}\n" for b in body) + "}\n"

    def exp2_neg() -> str:
        n = "-" + L.to_int("n")
        body = [f"float n = {L.round_even('s')};", "float t = n - s;",
                *_horner(L, "p", ev.EXP2_NEG_C, "t"), f"return {L.scale_pow2('p', n)};"]
        return "float mg_exp2_neg(float s) {\n" + "".join(f"    {b}\n" for b in body) + "}\n"

    def cos_2pi() -> str:
        body = [f"float s = 0.25 - abs(u - {L.round_even('u')});", "float s2 = s * s;",
                *_horner(L, "p", ev.SIN_C, "s2"), "return p * s;"]
        return "float mg_cos_2pi(float u) {\n" + "".join(f"    {b}\n" for b in body) + "}\n"

    ctx.helper("exp2", exp2)
    ctx.helper("exp2_neg", exp2_neg)
    ctx.helper("cos_2pi", cos_2pi)
