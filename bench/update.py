"""Benchmark model updating (printed, not a timed test): ``sledyne update``'s fit on the bundled deck.

The case (issue 16's speed target: 6 modes and 4 parameters in ≤ 10 s): the bundled MX forebody
(``examples/mx_forebody_a.bdf``) with four of ``examples/update_thesis_targets.yaml``'s parameters —
floor and roof face sheets (PQUAD1 1 and 2 FACES), the floor's NSM (PQUAD1 1 NSM), the posts' area
(PROD 5 A) — scaled by known factors; the targets are that deck's first six elastic modes (by number),
with their shapes at ``--sensors`` grids spread over the sled (T1-T3: a modal survey's
accelerometers), so the fit must give the factors back. Modes 5 and 6 of this family lie within 1 Hz
of each other and trade places between the start and the truth: by frequency alone they pair wrongly
(``--sensors 0``: the fit stops 0.5-2 % off the truth); the shapes pair them by MAC. Prints the wall
time of the whole update, the time of its modal solves and Jacobians, the evaluations, and each
factor against the truth.

    .venv/bin/python bench/update.py [--factors 1.2,0.85,1.1,0.9] [--modes 6] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.fe import update  # noqa: E402
from solver.fe.io import load_model  # noqa: E402
from solver.fe.modal import solve_modes  # noqa: E402
from solver.fe.sensitivity import Parameter, apply_factors  # noqa: E402

PARAMETERS = [("PQUAD1", 1, "FACES"), ("PQUAD1", 2, "FACES"), ("PQUAD1", 1, "NSM"), ("PROD", 5, "A")]


def _timed(fn, bucket: dict, key: str):
    def wrapped(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            bucket[key] = bucket.get(key, 0.0) + time.perf_counter() - t
            bucket[key + "_calls"] = bucket.get(key + "_calls", 0) + 1

    return wrapped


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factors", default="1.2,0.85,1.1,0.9", help="the truth, one factor per parameter")
    ap.add_argument("--modes", type=int, default=6, help="target modes (the first N elastic ones)")
    ap.add_argument("--sensors", type=int, default=12, help="grids with measured shapes (T1-T3); 0: frequencies only")
    ap.add_argument("--json", action="store_true", help="last line: one JSON object")
    args = ap.parse_args(argv)
    truth = np.array([float(v) for v in args.factors.split(",")])
    model = load_model(ROOT / "examples" / "mx_forebody_a.bdf")
    params = [Parameter(c, i, f, (0.5, 2.0)) for c, i, f in PARAMETERS]
    true_modes = solve_modes(apply_factors(model, params, truth), args.modes + 6, normalization="mass")
    elastic = [j for j in range(true_modes.n_modes) if true_modes.frequencies_hz[j] > 1.0][: args.modes]
    grids = sorted(model.grid_index)[:: max(1, len(model.grid_index) // max(args.sensors, 1))][: args.sensors]

    def target(j: int) -> dict:
        """Mode j of the truth as a survey gives it: its frequency, and its shape at the sensor grids."""
        phi = true_modes.shapes[:, j]
        survey = {
            g: {c: float(phi[6 * model.grid_index[g] + i]) for i, c in enumerate(("T1", "T2", "T3"))} for g in grids
        }
        return {"frequency_hz": float(true_modes.frequencies_hz[j])} | ({"shape": survey} if grids else {})

    spec = update.UpdateSpec.model_validate(
        {
            "modes": [target(j) for j in elastic],
            "parameters": [{"card": c, "id": i, "field": f, "bounds": [0.5, 2.0]} for c, i, f in PARAMETERS],
        }
    )
    spent: dict = {}
    real_solve, real_derivs = update.solve_modes, update.matrix_derivatives
    update.solve_modes = _timed(real_solve, spent, "modal_solves_s")
    update.matrix_derivatives = _timed(real_derivs, spent, "matrix_derivatives_s")
    try:
        t = time.perf_counter()
        result = update.update_model(model, spec)
        wall = time.perf_counter() - t
    finally:
        update.solve_modes, update.matrix_derivatives = real_solve, real_derivs
    error = np.abs(result.factors / truth - 1.0)
    print(f"update: {args.modes} modes, {len(params)} parameters on the bundled deck: {wall:.2f} s wall "
          f"(target ≤ 10 s), {result.iterations} evaluations, converged {result.converged}")  # fmt: skip
    print(f"  modal solves {spent.get('modal_solves_s', 0):.2f} s ({spent.get('modal_solves_s_calls', 0)}), "
          f"matrix derivatives {spent.get('matrix_derivatives_s', 0):.2f} s "
          f"({spent.get('matrix_derivatives_s_calls', 0)} Jacobians)")  # fmt: skip
    for p, x, x_true in zip(params, result.factors, truth, strict=True):
        print(f"  {p.label:18s} factor {x:.6f}  truth {x_true:.6f}  error {abs(x / x_true - 1):.2e}")
    if args.json:
        print(json.dumps({"wall_s": wall, "evaluations": result.iterations, "max_factor_error": float(error.max()),
                          **{k: v for k, v in spent.items()}}))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
