"""The 3-D ride's observer (``kernel.observe``) as LLVM IR on vectors of four lanes, for one sled.

``kernel.observe`` walks the lanes one at a time: the divergence tests, each slipper's vertical and
lateral sums, the contact counters and three peaks a slipper with ``math.hypot`` for the resultant,
every step. Here the same work is vector code on four lanes at once with the sled's contact table
baked in (which slipper and direction each contact adds to, its 1/k), updates of lanes that are
diverged (or diverge now) masked out as ``observe``'s ``continue`` leaves them:

- divergence: Σ|η̈_i| in ``observe``'s order, the largest |spring|/k with its contact (the first
  of equals), the same tests and records;
- vertical and lateral peaks: |F| > the peak, η̈ copied only where a lane has a new peak;
- the resultant: √(F_v² + F_l²) is needed only where it can beat the peak, so its square is
  compared first, F_v² + F_l² against the peak² by a margin (1 − 10⁻¹²) far wider than their
  rounding; the few candidates this leaves are finished by the caller with ``math.hypot``
  exactly as ``observe`` does (``resultant_candidates``), so the peaks keep their bits.

The intrinsic returns (lanes diverged now, resultant candidates). ``scratch`` rows (VL each):
0 … S−1 the vertical sums, S … 2S−1 the lateral ones, 2S … 3S−1 the candidates (1.0 or 0.0).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from solver.ride import kernel as planar
from solver.ride.spatial.kernel import DIV_CONTACT, DIV_NONFINITE, LATERAL_PEAK, P_ABS, P_SIGNED, P_TIME, VERTICAL_PEAK
from solver.ride.spatial.lanes_ir import DOUBLE, I64, _data, _Lanes, group_width

RESULTANT_MARGIN = 1.0 - 1e-12  # F² > peak²·margin before √ is worth taking (module docstring)
TINY_PEAK = 1e-150  # below it the squares may underflow: every lane is a candidate


def observe_intrinsic(slipper_of, lateral, inv_k, n_slippers: int, n: int):
    """``run(t, h, f, ws, tag, bound, obs, scratch, peak, peak_acc, status, div)`` → (fresh, candidates)."""
    slipper_of, lateral, inv_k = [int(s) for s in slipper_of], [int(x) for x in lateral], [float(x) for x in inv_k]
    C, S = len(slipper_of), int(n_slippers)

    @intrinsic
    def run(typingctx, t, h, f, ws, tag, bound, obs, scratch, peak, peak_acc, status, div):
        VL = tag.count
        width = group_width(VL)

        def codegen(context, builder, signature, args):
            vec = _Lanes(builder, width)
            const, b = vec.const, builder
            fp, wp, op, sp, pp, ap, stp, dp = (
                _data(context, builder, signature, args, i) for i in (2, 3, 6, 7, 8, 9, 10, 11)
            )
            tv, hv, bound_v = vec.splat(args[0]), vec.splat(args[1]), vec.splat(args[5])
            h_positive = b.fcmp_ordered(">", args[1], ir.Constant(DOUBLE, 0.0))
            it = ir.VectorType(I64, width) if width > 1 else I64
            mask_bits = ir.IntType(width)
            fresh = cgutils.alloca_once_value(b, ir.Constant(I64, 0))
            candidates = cgutils.alloca_once_value(b, ir.Constant(I64, 0))

            absv = vec.abs

            def count(mask):
                bits = b.bitcast(mask, mask_bits) if width > 1 else mask
                return b.zext(b.call(_ctpop(b.module, mask_bits), [bits]), I64)

            def any_of(mask):
                bits = b.bitcast(mask, mask_bits) if width > 1 else mask
                return b.icmp_unsigned("!=", bits, ir.Constant(mask_bits, 0))

            def masked_store(mask, value, base, lane, row):
                old = vec.load(base, lane, row, VL)
                vec.store(b.select(mask, value, old), base, lane, row, VL)

            with cgutils.for_range(b, ir.Constant(I64, VL // width)) as loop:
                lane = b.mul(loop.index, ir.Constant(I64, width))
                status_p = b.gep(stp, [lane])
                status_v = b.load(b.bitcast(status_p, it.as_pointer()) if width > 1 else status_p, align=8)
                zero_i = ir.Constant(it, [0] * width) if width > 1 else ir.Constant(I64, 0)
                live0 = b.icmp_signed("==", status_v, zero_i)
                with cgutils.if_likely(b, any_of(live0)):
                    total = const(0.0)
                    for i in range(n):
                        total = b.fadd(total, absv(vec.load(fp, lane, n + i, VL)))
                    worst, where = const(0.0), const(0.0)
                    for c in range(C):
                        spring = vec.load(wp, lane, planar.WS_ROWS * c + planar.W_SPRING, VL)
                        d = b.fmul(absv(spring), const(inv_k[c]))
                        more = b.fcmp_ordered(">", d, worst)
                        worst, where = b.select(more, d, worst), b.select(more, const(float(c)), where)
                    nonfinite = b.fcmp_unordered(">=", total, const(float("inf")))  # not total < inf
                    too_far = b.fcmp_unordered(">", worst, bound_v)  # not worst <= bound
                    now = b.and_(live0, b.or_(nonfinite, too_far))
                    with cgutils.if_unlikely(b, any_of(now)):
                        one = ir.Constant(it, [1] * width) if width > 1 else ir.Constant(I64, 1)
                        ptr = b.bitcast(status_p, it.as_pointer()) if width > 1 else status_p
                        b.store(b.select(now, one, status_v), ptr, align=8)
                        masked_store(now, tv, dp, lane, 0)
                        masked_store(now, b.select(nonfinite, const(DIV_NONFINITE), const(DIV_CONTACT)), dp, lane, 1)
                        masked_store(now, where, dp, lane, 2)
                        masked_store(now, b.select(nonfinite, total, worst), dp, lane, 3)
                        b.store(b.add(b.load(fresh), count(now)), fresh)
                    live = b.and_(live0, b.not_(b.or_(nonfinite, too_far)))
                    sums = [const(0.0)] * (2 * S)
                    for c in range(C):
                        row = planar.WS_ROWS * c
                        tot = vec.load(wp, lane, row + planar.W_TOTAL, VL)
                        st = vec.load(wp, lane, row + planar.W_STATE, VL)
                        k = lateral[c] * S + slipper_of[c]
                        sums[k] = b.fadd(sums[k], tot)
                        engaged = absv(st)
                        prev = vec.load(op, lane, 3 * c, VL)
                        time = vec.load(op, lane, 3 * c + 2, VL)
                        impacts = vec.load(op, lane, 3 * c + 1, VL)
                        counted = b.and_(
                            live, b.and_(_splat_bit(b, h_positive, width), b.fcmp_unordered("!=", st, prev))
                        )
                        vec.store(b.select(b.and_(live, _splat_bit(b, h_positive, width)),
                                           b.fadd(time, b.fmul(hv, engaged)), time), op, lane, 3 * c + 2, VL)  # fmt: skip
                        vec.store(b.select(counted, b.fadd(impacts, engaged), impacts), op, lane, 3 * c + 1, VL)
                        vec.store(b.select(live, st, prev), op, lane, 3 * c, VL)
                    for s in range(S):
                        fv, fl = sums[s], sums[S + s]
                        vec.store(fv, sp, lane, s, VL)
                        vec.store(fl, sp, lane, S + s, VL)
                        for kind, value in ((VERTICAL_PEAK, fv), (LATERAL_PEAK, fl)):
                            base = (s * 3 + kind) * 3
                            top = vec.load(pp, lane, base + P_ABS, VL)
                            new = b.and_(live, b.fcmp_ordered(">", absv(value), top))
                            with cgutils.if_unlikely(b, any_of(new)):
                                vec.store(b.select(new, absv(value), top), pp, lane, base + P_ABS, VL)
                                masked_store(new, value, pp, lane, base + P_SIGNED)
                                masked_store(new, tv, pp, lane, base + P_TIME)
                                for i in range(n):
                                    masked_store(new, vec.load(fp, lane, n + i, VL), ap, lane, (s * 3 + kind) * n + i)
                        top = vec.load(pp, lane, (s * 3 + 2) * 3 + P_ABS, VL)
                        square = b.fadd(b.fmul(fv, fv), b.fmul(fl, fl))
                        near = b.or_(b.fcmp_unordered(">", square, b.fmul(b.fmul(top, top), const(RESULTANT_MARGIN))),
                                     b.fcmp_ordered("<", top, const(TINY_PEAK)))  # fmt: skip
                        cand = b.and_(live, near)
                        vec.store(b.select(cand, const(1.0), const(0.0)), sp, lane, 2 * S + s, VL)
                        b.store(b.add(b.load(candidates), count(cand)), candidates)
            result = context.make_tuple(builder, signature.return_type, [b.load(fresh), b.load(candidates)])
            return result

        sig = types.UniTuple(types.int64, 2)(t, h, f, ws, tag, bound, obs, scratch, peak, peak_acc, status, div)
        return sig, codegen

    return run


def _ctpop(module, bits):
    return cgutils.get_or_insert_function(module, ir.FunctionType(bits, [bits]), f"llvm.ctpop.i{bits.width}")


def _splat_bit(builder, bit, width):
    if width == 1:
        return bit
    vt = ir.VectorType(ir.IntType(1), width)
    vec = ir.Constant(vt, ir.Undefined)
    for j in range(width):
        vec = builder.insert_element(vec, bit, ir.Constant(ir.IntType(32), j))
    return vec


OBSERVE = '''
_observe_lanes = observe_intrinsic({slipper_of}, {lateral}, {inv_k}, {slippers}, {n})


@_inline  # inlined: a call passes its sixteen arrays field by field, every step
def observe(t, h, y, f, ws, tag, contacts, slipper_of, lateral, bound, obs, per_slipper, peak, peak_acc, status, div):
    """``kernel.observe``'s records, vector code on four lanes (``observe_ir``); the resultant's
    candidates finished here as ``observe`` does them."""
    VL = len(tag)
    S = {slippers}
    n = f.shape[0] // VL // 2
    fresh, candidates = _observe_lanes(t, h, f, ws, tag, bound, obs, per_slipper, peak, peak_acc, status, div)
    if candidates:
        for s in range(S):
            for b in range(VL):
                if per_slipper[(2 * S + s) * VL + b] != 0.0 and status[b] == 0:  # a stale flag: diverged
                    value = math.hypot(per_slipper[s * VL + b], per_slipper[(S + s) * VL + b])
                    if abs(value) > peak[s, RESULTANT_PEAK, P_ABS, b]:
                        peak[s, RESULTANT_PEAK, P_ABS, b] = abs(value)
                        peak[s, RESULTANT_PEAK, P_SIGNED, b] = value
                        peak[s, RESULTANT_PEAK, P_TIME, b] = t
                        for i in range(n):
                            peak_acc[s, RESULTANT_PEAK, i, b] = f[(n + i) * VL + b]
    return fresh

'''


def observe_source(slipper_of, lateral, contacts_inv_k, n_slippers: int, n: int) -> str:
    """The generated module's ``observe`` for this sled's contact table."""
    return OBSERVE.format(slipper_of=[int(s) for s in slipper_of], lateral=[int(x) for x in lateral],
                          inv_k=[float(x) for x in contacts_inv_k], slippers=int(n_slippers), n=int(n))  # fmt: skip
