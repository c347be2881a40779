"""``sledyne modes MODEL``: normal modes with the deck's own SPC and METHOD selections."""

from __future__ import annotations

import sys

from cli.common import add_model_command, load_structural_model, model_notes, print_json
from cli.main import UserError


def register(sub) -> None:
    summary = "normal modes of a model (NASTRAN deck or native YAML/JSON)"
    modes_help = "number of modes (default: the deck's METHOD, else 10)"
    add_model_command(sub, "modes", summary, run, "--modes", type=int, default=None, help=modes_help)


def run(args) -> int:
    if args.modes is not None and args.modes < 1:
        raise UserError("--modes must be at least 1")
    from solver.fe.errors import ModelError
    from solver.fe.modal import solve_modes
    from solver.fe.participation import direction_fractions, mode_kinds

    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    try:
        result = solve_modes(model, args.modes)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    vertical = direction_fractions(result)[:, 2]
    if args.json:
        print_json(
            {
                "frequencies_hz": result.frequencies_hz.tolist(),
                "generalized_mass": result.generalized_mass.tolist(),
                "vertical_participation": vertical.tolist(),
            }
        )
        return 0
    kinds = mode_kinds(result)
    out = sys.stdout
    out.write(f"{model.title or args.model}\n")
    out.write(f"units {model.units}; {len(model.grids)} grids, {model.element_count()} elements\n\n")
    out.write(f"{'mode':>4}  {'frequency Hz':>14}  {'gen. mass':>12}  {'vertical':>8}  kind\n")
    for j in range(result.n_modes):
        out.write(
            f"{j + 1:>4}  {result.frequencies_hz[j]:>14.6g}  {result.generalized_mass[j]:>12.5g}  "
            f"{vertical[j]:>8.3f}  {kinds[j]}\n"
        )
    out.write(
        f"\nnormalization: {result.normalization}; mass orthogonality error {result.orthogonality_error:.1e}; "
        f"max residual {result.residuals.max():.1e}\n"
    )
    for note in model_notes(model) + result.notes:
        out.write(f"note: {note}\n")
    return 0
