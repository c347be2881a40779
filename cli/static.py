"""``sledyne static MODEL``: linear statics under the deck's LOAD set."""

from __future__ import annotations

import sys

import numpy as np

from cli.common import add_model_command, load_structural_model, model_notes, print_json
from cli.main import UserError


def register(sub) -> None:
    summary = "static displacements and strain energy under the deck's LOAD set"
    load_help = "load set id (default: case control LOAD =)"
    add_model_command(sub, "static", summary, run, "--load", type=int, default=None, help=load_help)


def run(args) -> int:
    from solver.fe.errors import ModelError
    from solver.fe.static import solve_static

    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    try:
        result = solve_static(model, load_set=args.load)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    disp = {str(int(g)): row.tolist() for g, row in zip(result.grid_ids, result.displacements_cd, strict=True)}
    if args.json:
        print_json({"displacements": disp, "strain_energy": result.total_strain_energy})
        return 0
    out = sys.stdout
    out.write(f"{model.title or args.model}\nunits {model.units}\n\n")
    out.write(f"{'grid':>8} " + " ".join(f"{c:>13}" for c in ("T1", "T2", "T3", "R1", "R2", "R3")) + "\n")
    for g, row in zip(result.grid_ids, result.displacements_cd, strict=True):
        out.write(f"{int(g):>8} " + " ".join(f"{v:>13.6e}" for v in row) + "\n")
    out.write("\nstrain energy by element type:\n")
    for family, (_, energy) in result.element_energy.items():
        out.write(f"  {family:<8} {np.sum(energy):.6e}\n")
    out.write(f"total strain energy {result.total_strain_energy:.6e} (½Fᵀu {result.load_work:.6e})\n")
    for note in model_notes(model) + result.notes:
        out.write(f"note: {note}\n")
    return 0
