"""Arithmetic of the generated RK4 steps: ``fma`` and mode pairs as 2-lane vectors.

``fma(a, b, c)`` is ``a * b + c`` with one rounding (``llvm.fma``), the same result in
scalar and SIMD code. The ``p*`` functions operate on pairs of modes, ``UniTuple(float64,
2)`` mapped onto ``<2 x double>``: the single-trajectory step for even N runs the scalar
step's arithmetic two modes at a time (``pfma`` rounds as ``fma``). With
``NUMBA_DISABLE_JIT=1`` all of them are plain Python (``fma`` in exact rational
arithmetic, rounded once: the compiled results, slowly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from fractions import Fraction
from typing import Any

from llvmlite import ir
from numba import config, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["fma", "padd", "pfma", "plo_hi", "pmul", "psub", "pswap"]

Pair = tuple[float, float]


def _py_fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once (exact rational arithmetic; non-finite operands: a * b + c)."""
    if math.isfinite(a) and math.isfinite(b) and math.isfinite(c):
        return float(Fraction(a) * Fraction(b) + Fraction(c))
    return a * b + c


def _py_pfma(a: Pair, b: Pair, c: Pair) -> Pair:
    return (_py_fma(a[0], b[0], c[0]), _py_fma(a[1], b[1], c[1]))


def _py_padd(a: Pair, b: Pair) -> Pair:
    return (a[0] + b[0], a[1] + b[1])


def _py_psub(a: Pair, b: Pair) -> Pair:
    return (a[0] - b[0], a[1] - b[1])


def _py_pmul(a: Pair, b: Pair) -> Pair:
    return (a[0] * b[0], a[1] * b[1])


def _py_plo_hi(a: Pair, b: Pair) -> Pair:
    return (a[0], b[1])


def _py_pswap(a: Pair) -> Pair:
    return (a[1], a[0])


def _compiled() -> dict[str, Callable[..., Any]]:
    v2 = ir.VectorType(ir.DoubleType(), 2)
    p2 = types.UniTuple(types.float64, 2)
    i32 = ir.IntType(32)

    def vec(builder: Any, t: Any) -> Any:
        v = ir.Constant(v2, ir.Undefined)
        for i in range(2):
            v = builder.insert_element(v, builder.extract_value(t, i), ir.Constant(i32, i))
        return v

    def tup(context: Any, builder: Any, v: Any) -> Any:
        out = context.get_constant_undef(p2)
        for i in range(2):
            out = builder.insert_value(out, builder.extract_element(v, ir.Constant(i32, i)), i)
        return out

    @intrinsic
    def fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.fma(*args)

        return types.float64(types.float64, types.float64, types.float64), codegen

    @intrinsic
    def pfma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(v2, [v2] * 3), "llvm.fma.v2f64")
            return tup(context, builder, builder.call(f, [vec(builder, x) for x in args]))

        return p2(p2, p2, p2), codegen

    def binop(op: str) -> Any:
        @intrinsic
        def pair_op(typingctx: Any, a: Any, b: Any) -> Any:
            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return tup(context, builder, getattr(builder, op)(vec(builder, args[0]), vec(builder, args[1])))

            return p2(p2, p2), codegen

        return pair_op

    def shuffle(mask: tuple[int, int], unary: bool) -> Any:
        m = ir.Constant(ir.VectorType(i32, 2), list(mask))

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            a = vec(builder, args[0])
            b = a if unary else vec(builder, args[1])
            return tup(context, builder, builder.shuffle_vector(a, b, m))

        if unary:

            @intrinsic
            def one(typingctx: Any, a: Any) -> Any:
                return p2(p2), codegen

            return one

        @intrinsic
        def two(typingctx: Any, a: Any, b: Any) -> Any:
            return p2(p2, p2), codegen

        return two

    return {
        "fma": fma,
        "pfma": pfma,
        "padd": binop("fadd"),
        "psub": binop("fsub"),
        "pmul": binop("fmul"),
        "plo_hi": shuffle((0, 3), unary=False),
        "pswap": shuffle((1, 0), unary=True),
    }


if config.DISABLE_JIT:  # type: ignore[attr-defined]
    fma, pfma, padd, psub, pmul, plo_hi, pswap = (
        _py_fma,
        _py_pfma,
        _py_padd,
        _py_psub,
        _py_pmul,
        _py_plo_hi,
        _py_pswap,
    )
else:
    _ops = _compiled()
    fma, pfma, padd, psub, pmul = _ops["fma"], _ops["pfma"], _ops["padd"], _ops["psub"], _ops["pmul"]
    plo_hi, pswap = _ops["plo_hi"], _ops["pswap"]
