"""Fused multiply-add for the compiled ride: a·b + c with one rounding (IEEE 754 fusedMultiplyAdd).

``llvm.fma`` always fuses. With the processor's FMA instructions (x86-64 since Haswell/Zen,
every AArch64) it is one instruction, scalar or vector alike; without them it is a correctly
rounded library call. So a lane gives the same bits whether it is computed alone or in a
vectorized batch. Fast-math contraction, by contrast, lets the compiler fuse or not as it sees
fit, and the scalar and vector versions of one loop could then differ.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (float64 arguments)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen
