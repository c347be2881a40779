"""LLVM IR for a generated lane program (``codegen.program``): one vector of lanes at a time.

Neither of LLVM's vectorizers takes numba's version of such a body: the loop vectorizer wants runtime
alias checks between every array and gives up on short lane counts, and the SLP vectorizer does not
pack numba's indexed loads. So the program is emitted as IR on ``<WIDTH x double>`` (or ``double``
when the lane count is not a multiple of the width) in a loop over groups of lanes, as a numba
intrinsic. WIDTH is 8: on AVX-512 that is one register (the bench sled rode 1.3-1.4× faster than on
4), on AVX2 two, whose independent halves hide the multiply-add latency (1.4-1.9× faster). The
operations are the ones numba emits for the same source, with no fast-math flags, so each lane has
the bits it would have alone: ``fma`` is ``llvm.fma``, the contact law is ``contact.natural_slipper_force``'s
comparisons and selects.

Two intrinsics:

- ``lane_intrinsic``: one evaluation, f = y'(y), as ``kernel.evaluate``.
- ``pece_intrinsic``: a whole AB4/AM4 step for each group of lanes in turn — predict, evaluate,
  correct, evaluate — so the group's state and derivative history are read once and written once a
  step and stay in registers and L1 between the four phases (unfused, each phase streams the 2n
  rows of every lane through the cache). Predictor and corrector are ``integrators.sledyne``'s
  ``predict`` and ``correct``, operation for operation, so the step has the unfused loop's bits.
"""

from __future__ import annotations

import os

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

ARRAYS = ("y", "f", "rails", "ws")


def _lane_width() -> int:
    """8 doubles a vector, whatever the host: one AVX-512 register, or two AVX2 registers whose
    independent halves keep both multiply-add pipes busy where one 4-lane chain waits on its own
    latency (the bench sled on a 2-core Zen 3: 532-578 rides/s at 8 against 292-398 at 4; 16 spills
    and rode 357). $SLEDYNE_LANE_WIDTH (1, 4 or 8) overrides it (to measure one against the other)."""
    forced = os.environ.get("SLEDYNE_LANE_WIDTH")
    if forced:
        if forced not in ("1", "4", "8"):
            raise ValueError(f"SLEDYNE_LANE_WIDTH must be 1, 4 or 8, not {forced!r}")
        return int(forced)
    return 8


WIDTH = _lane_width()
DOUBLE = ir.DoubleType()
I64 = ir.IntType(64)


class _Lanes:
    """Vector helpers for one intrinsic body (``group_width`` lanes an operation)."""

    def __init__(self, builder, width):
        self.b, self.width = builder, width
        self.vt = ir.VectorType(DOUBLE, width) if width > 1 else DOUBLE
        suffix = f"v{width}f64" if width > 1 else "f64"
        self._fma = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(self.vt, [self.vt] * 3), f"llvm.fma.{suffix}"
        )

    def fma(self, a, x, c):
        return self.b.call(self._fma, [a, x, c])

    def abs(self, x):
        suffix = f"v{self.width}f64" if self.width > 1 else "f64"
        fabs = cgutils.get_or_insert_function(self.b.module, ir.FunctionType(self.vt, [self.vt]), f"llvm.fabs.{suffix}")
        return self.b.call(fabs, [x])

    def splat(self, x):
        if self.width == 1:
            return x
        vec = ir.Constant(self.vt, ir.Undefined)
        for j in range(self.width):
            vec = self.b.insert_element(vec, x, ir.Constant(ir.IntType(32), j))
        return vec

    def const(self, c):
        return ir.Constant(self.vt, [float(c)] * self.width) if self.width > 1 else ir.Constant(DOUBLE, float(c))

    def pointer(self, base, lane, row, VL):
        ptr = self.b.gep(base, [self.b.add(lane, ir.Constant(I64, row * VL))])
        return self.b.bitcast(ptr, self.vt.as_pointer()) if self.width > 1 else ptr

    def load(self, base, lane, row, VL):
        return self.b.load(self.pointer(base, lane, row, VL), align=8)

    def store(self, value, base, lane, row, VL):
        self.b.store(value, self.pointer(base, lane, row, VL), align=8)


def group_width(VL: int) -> int:
    """Lanes one vector operation takes for a batch of VL lanes: WIDTH, 4 or (scalar code) 1."""
    return next(w for w in (WIDTH, 4, 1) if VL % w == 0)


def _shared(v, ops, fraction_p, load_p, vec: _Lanes) -> dict:
    """The values every lane shares: v, the contacts' fractions ``fr<c>`` and the loads ``l<i>``."""
    b = vec.b
    shared = {"v": vec.splat(v)}
    names = {x for op in ops for x in op[2:] if isinstance(x, str)}
    for name in names:
        if name.startswith("fr") or (name.startswith("l") and name[1:].isdigit()):
            base, i = (fraction_p, int(name[2:])) if name.startswith("fr") else (load_p, int(name[1:]))
            shared[name] = vec.splat(b.load(b.gep(base, [ir.Constant(I64, i)])))
    return shared


def emit_program(ops, vec: _Lanes, shared: dict, load, store) -> None:
    """The operations of ``ops`` for one group of lanes: ``load(array, row)`` gives a value,
    ``store(array, row, value)`` takes one."""
    builder, const = vec.b, vec.const
    values = dict(shared)

    def val(x):
        return const(x) if isinstance(x, float) else values[x]

    for op in ops:
        kind, dest = op[0], op[1]
        if kind == "load":
            values[dest] = load(op[2], op[3])
        elif kind == "store":
            store(op[2], op[3], val(op[4]))
        elif kind == "fma":
            values[dest] = vec.fma(val(op[2]), val(op[3]), val(op[4]))
        elif kind == "add":
            values[dest] = builder.fadd(val(op[2]), val(op[3]))
        elif kind == "sub":
            values[dest] = builder.fsub(val(op[2]), val(op[3]))
        elif kind == "mul":
            values[dest] = builder.fmul(val(op[2]), val(op[3]))
        elif kind == "neg":
            values[dest] = builder.fneg(val(op[2]))
        elif kind == "abs":
            values[dest] = vec.abs(val(op[2]))
        elif kind == "slipper":  # contact.natural_slipper_force, operation for operation
            (sp, dm, tot, st), r, rate = dest, val(op[2]), val(op[3])
            k, c, gap = op[4], op[5], op[6]
            above = builder.fcmp_ordered(">=", r, const(gap))
            below = builder.fcmp_ordered("<", r, const(-gap))
            edge = builder.select(below, const(-gap), builder.select(above, const(gap), r))
            values[sp] = builder.fmul(const(-k), builder.fsub(r, edge))
            damping = builder.select(builder.or_(above, below), const(c), const(0.0))
            values[dm] = builder.fmul(damping, rate)
            values[tot] = vec.fma(builder.fneg(damping), rate, values[sp])
            values[st] = builder.select(below, const(-1.0), builder.select(above, const(1.0), const(0.0)))
        else:
            raise ValueError(f"unknown operation {kind!r}")


def _data(context, builder, signature, args, i):
    return context.make_array(signature.args[i])(context, builder, args[i]).data


def lane_intrinsic(ops, full: bool):
    """An intrinsic ``run(y, f, rails, ws, tag, v, fraction, load)`` executing ``ops`` for every lane
    (VL = len(tag)); the ``ws`` stores only when ``full``."""

    @intrinsic
    def run(typingctx, y, f, rails, ws, tag, v, fraction, load):
        VL = tag.count
        width = group_width(VL)

        def codegen(context, builder, signature, args):
            vec = _Lanes(builder, width)
            data = {name: _data(context, builder, signature, args, i) for i, name in enumerate(ARRAYS)}
            shared = _shared(args[5], ops, _data(context, builder, signature, args, 6),
                             _data(context, builder, signature, args, 7), vec)  # fmt: skip
            with cgutils.for_range(builder, ir.Constant(I64, VL // width)) as loop:
                lane = builder.mul(loop.index, ir.Constant(I64, width))

                def store(array, row, value):
                    if array != "ws" or full:
                        vec.store(value, data[array], lane, row, VL)

                emit_program(ops, vec, shared, lambda array, row: vec.load(data[array], lane, row, VL), store)
            return context.get_dummy_value()

        return types.none(y, f, rails, ws, tag, v, fraction, load), codegen

    return run


def pece_intrinsic(ops, rows: int):
    """An intrinsic ``step(y, fp, f0, f1, f2, f3, rails, ws, tag, v, c, fraction, load)``: one PECE
    step of every lane (``rows`` = 2n), y in place, f_{n+1} written over f3 = f_{n−3} (the history's
    free slot); c = h/24; the ``ws`` rows of the corrected evaluation stored. ``fp`` (2n·VL) holds
    the predicted evaluation's derivatives until the corrector reads them."""

    @intrinsic
    def step(typingctx, y, fp, f0, f1, f2, f3, rails, ws, tag, v, c, fraction, load):
        VL = tag.count
        width = group_width(VL)

        def codegen(context, builder, signature, args):
            vec = _Lanes(builder, width)
            yp, fq, h0, h1, h2, h3, rp, wp = (_data(context, builder, signature, args, i) for i in range(8))
            shared = _shared(args[9], ops, _data(context, builder, signature, args, 11),
                             _data(context, builder, signature, args, 12), vec)  # fmt: skip
            cv, const = vec.splat(args[10]), vec.const
            fmul, fadd = builder.fmul, builder.fadd
            with cgutils.for_range(builder, ir.Constant(I64, VL // width)) as loop:
                lane = builder.mul(loop.index, ir.Constant(I64, width))
                # Each row's predicted and corrected value is formed where the evaluation first reads it,
                # from rows read again from memory (unchanged until then): values held across the
                # evaluations would be spilled to the stack, which costs more than the loads. For the same
                # reason the predicted derivatives go to ``fp`` and are read back by the corrector.
                predicted, corrected, written = {}, {}, set()

                def predict(r):
                    if r not in predicted:  # AB4, as ``predict``
                        inner = vec.fma(
                            const(-59.0), vec.load(h1, lane, r, VL), fmul(const(55.0), vec.load(h0, lane, r, VL))
                        )
                        inner = vec.fma(const(37.0), vec.load(h2, lane, r, VL), inner)
                        inner = vec.fma(const(-9.0), vec.load(h3, lane, r, VL), inner)
                        predicted[r] = vec.fma(cv, inner, vec.load(yp, lane, r, VL))
                    return predicted[r]

                def correct(r):
                    if r not in corrected:  # AM4, as ``correct``
                        inner = vec.fma(
                            const(19.0), vec.load(h0, lane, r, VL), fmul(const(9.0), vec.load(fq, lane, r, VL))
                        )
                        inner = vec.fma(const(-5.0), vec.load(h1, lane, r, VL), inner)
                        corrected[r] = vec.fma(cv, fadd(inner, vec.load(h2, lane, r, VL)), vec.load(yp, lane, r, VL))
                        vec.store(corrected[r], yp, lane, r, VL)
                    return corrected[r]

                def keep(array, row, value):
                    if array == "f":
                        written.add(row)
                        vec.store(value, fq, lane, row, VL)

                emit_program(ops, vec, shared, lambda array, row: predict(row) if array == "y" else
                             vec.load(rp, lane, row, VL), keep)  # fmt: skip
                if len(written) != rows:
                    raise ValueError("the lane program does not write every derivative row")
                out = {"f": h3, "ws": wp}
                emit_program(ops, vec, shared, lambda array, row: correct(row) if array == "y" else
                             vec.load(rp, lane, row, VL),
                             lambda array, row, value: vec.store(value, out[array], lane, row, VL))  # fmt: skip
                for r in range(rows):
                    correct(r)
            return context.get_dummy_value()

        return types.none(y, fp, f0, f1, f2, f3, rails, ws, tag, v, c, fraction, load), codegen

    return step
