"""``sledyne export STUDY|DIR --format csv|parquet|hdf5|bdf``: a study's results as files.

- ``csv`` / ``parquet``: the per-realization table (one row per case and realization);
- ``hdf5``: every case's per-realization arrays, ``/case_<i>/<name>``, with the axis values as
  attributes;
- ``bdf``: the inertial load cases (eq. 41) of each case's realizations as NASTRAN FORCE decks,
  one file per case and one load set per slipper and realization — SLEDNAS's role, for users who
  check the loads in their own NASTRAN (the deck must restrain T1-T3 at the slipper grids).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np

from cli.main import UserError
from cli.report import resolve_study
from cli.study import DEFAULT_DATA_DIR, archive_dir

FORMATS = ("csv", "parquet", "hdf5", "bdf")


def register(sub) -> None:
    p = sub.add_parser("export", help="export a study's results (csv, parquet, hdf5, or NASTRAN FORCE decks)")
    p.add_argument("study", help="study id, or an archive directory (its newest study)")
    p.add_argument("--format", required=True, choices=FORMATS)
    p.add_argument(
        "--output", "-o", default=None, help="file (csv/parquet/hdf5) or directory (bdf); default: beside the archive"
    )
    p.add_argument(
        "--out",
        default=None,
        help=f"archive directory for a study id (default: SLEDYNE_DATA_DIR, else {DEFAULT_DATA_DIR})",
    )
    p.add_argument(
        "--realizations", type=int, default=1, help="bdf: load cases of the first N realizations of each case"
    )
    p.set_defaults(run=run)


def run(args) -> int:
    from archive.reduce import reduce

    archive, study_id = resolve_study(args.study, archive_dir(args.out))
    try:
        results, parquet = reduce(archive, study_id)
        if parquet is None:
            raise UserError(f"study {study_id} has no finished runs yet")
        default = Path(archive.settings.data_dir) / "exports" / f"study-{study_id}"
        target = (
            Path(args.output) if args.output else default.with_suffix("" if args.format == "bdf" else f".{args.format}")
        )
        target.parent.mkdir(parents=True, exist_ok=True)
        if args.format == "parquet":
            shutil.copyfile(parquet, target)
        elif args.format == "csv":
            import pyarrow.csv as pacsv
            import pyarrow.parquet as pq

            pacsv.write_csv(pq.read_table(parquet), target)
        elif args.format == "hdf5":
            _write_hdf5(results, target)
        else:
            target.mkdir(parents=True, exist_ok=True)
            files = _write_force_decks(archive, results, target, args.realizations)
            sys.stdout.write("".join(f"{f}\n" for f in files))
            return 0
        sys.stdout.write(f"{target}\n")
        return 0
    finally:
        archive.close()


def _write_hdf5(results, target: Path) -> None:
    import h5py

    with h5py.File(target, "w") as f:
        f.attrs["study"] = results.study.id
        f.attrs["name"] = results.spec.name
        f.attrs["units"] = results.units
        f.attrs["slippers"] = json.dumps(results.slippers)
        f.attrs["dof_names"] = json.dumps(results.dof_names)
        f.attrs["seed_entropy"] = str(results.entropy)
        for case in results.cases:
            g = f.create_group(f"case_{case.index}")
            g.attrs["parameters"] = json.dumps(case.parameters)
            for name, values in case.arrays.items():
                g.create_dataset(name, data=values)


def _write_force_decks(archive, results, target: Path, n_realizations: int) -> list[Path]:
    """One bulk-data file per case: FORCE sets for every slipper peak of its first realizations."""
    from archive.inputs import run_input
    from archive.materialize import ride_document
    from solver.ride.inertial import InertialCase, inertial_loads, write_load_cases
    from solver.ride.spec import RideSpec, prepare

    files = []
    for member in archive.study_runs(results.study.id):
        if member.realization != 0:
            continue
        case = results.cases[member.case_index]
        if not case.arrays:
            continue
        doc = ride_document(archive, run_input(member.run.inputs, "ride"))
        prep = prepare(RideSpec.model_validate(dict(doc, seed=results.entropy)))
        loads = {}
        for r in range(min(n_realizations, len(case.arrays["status"]))):
            if case.arrays["status"][r] != 0:
                continue
            for s, name in enumerate(results.slippers):
                acc = np.asarray(case.arrays["peak_accelerations"][r, s])
                key = name if n_realizations == 1 else f"{name} realization {r}"
                loads[key] = InertialCase(
                    key, float(case.arrays["peak_time"][r, s]), acc, inertial_loads(prep.system, acc)
                )
        path = target / f"case{case.index}_inertial_loads.bdf"
        write_load_cases(path, prep.modal, loads)
        files.append(path)
    return files
