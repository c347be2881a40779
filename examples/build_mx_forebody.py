"""Build the bundled MX-forebody-configuration-A–like sled model (docs/design.md §9).

The thesis (Tischler 1980, §V "Model Description") gives the structure in words only — its
general-arrangement drawing (Fig. 8) and model plot (Fig. 9) are lost — so the dimensions,
stations and masses are assumptions, documented in ``examples/mx_forebody_a.md``. What the
thesis does fix is kept as written:

- a box forebody of aluminium honeycomb sandwich: roof and floor as QUAD1 sandwich plates; the
  floor's faces .144 in with a 1.856 in core, every other panel .126 in faces with a 1.874 in core;
- three longitudinal bulkheads (two side walls and a centre wall) and four transverse bulkheads,
  whose sandwich elements the revised model replaced by aluminium SHEAR and ROD elements;
- a homogeneous front fin of .19 in QUAD2/TRIA2 plates;
- 53 grids and 98 elements (63 in the original all-sandwich model: the 35 rods are the difference);
- the sled restrained against translation at its four slipper support points.

One set of numbers (``mx_forebody.design.SledDesign``) feeds both the native ``StructuralModel``
(``mx_forebody.native``) and the NASTRAN-95 deck (``mx_forebody.deck``, written by the project's
BDF writer), through the same card data (``mx_forebody.layout.deck_data``); every real is rounded
to what an 8-column field holds *before* either is made, so the deck read back is the model, digit
for digit. ``mx_forebody.report`` makes the document's tables.

Usage, from anywhere in the checkout::

    .venv/bin/python examples/build_mx_forebody.py            # write examples/mx_forebody_a.bdf
    .venv/bin/python examples/build_mx_forebody.py --doc      # … and the tables in mx_forebody_a.md
    .venv/bin/python examples/build_mx_forebody.py --modes    # print the six modes only
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]  # run as a script: the project, and this folder's package

from mx_forebody.deck import deck_for  # noqa: E402
from mx_forebody.design import SledDesign  # noqa: E402
from mx_forebody.native import build_model  # noqa: E402
from mx_forebody.report import doc_section, mode_rows, write_doc  # noqa: E402

DECK_PATH = HERE / "mx_forebody_a.bdf"
DOC_PATH = HERE / "mx_forebody_a.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", action="store_true", help="print the six modes and write nothing")
    parser.add_argument("--doc", action="store_true", help="also rewrite the generated section of the .md")
    args = parser.parse_args(argv)
    d = SledDesign()
    if args.modes:
        for r in mode_rows(build_model(d)):
            print(
                f"{r.number}  {r.frequency_hz:8.2f} Hz  {r.kind:<20}  vertical {r.vertical:.3f}  lateral {r.lateral:.3f}"
            )
        return 0
    DECK_PATH.write_text(deck_for(d))
    print(f"wrote {DECK_PATH.relative_to(HERE.parent)}")
    if args.doc:
        write_doc(doc_section(d), DOC_PATH)
        print(f"updated {DOC_PATH.relative_to(HERE.parent)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
