"""Exports of a study: tables, arrays, and NASTRAN FORCE decks that reproduce Table 3 in NASTRAN form."""

import json
import subprocess
import sys

import h5py
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest
import yaml
from study_support import EXAMPLES, small_study

from solver.fe.bdf import read_bdf
from solver.fe.modal_model import slipper_constraints
from solver.fe.static import solve_static


@pytest.fixture(scope="module")
def archive_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export")
    spec = tmp / "study.yaml"
    spec.write_text(yaml.safe_dump(small_study(realizations=2, chunk=2)))
    out = tmp / "data"
    cmd = [sys.executable, "-m", "cli", "study", str(spec), "--out", str(out), "--workers", "0", "--quiet", "--json"]
    doc = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    return out, doc


def export(out, fmt, *extra):
    proc = subprocess.run(
        [sys.executable, "-m", "cli", "export", str(out), "--format", fmt, *extra], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def test_tables_and_arrays(archive_dir):
    out, _ = archive_dir
    (csv_path,) = export(out, "csv")
    (parquet_path,) = export(out, "parquet")
    (h5_path,) = export(out, "hdf5")
    assert pacsv.read_csv(csv_path).num_rows == pq.read_table(parquet_path).num_rows == 4
    with h5py.File(h5_path) as f:
        assert json.loads(f["case_1"].attrs["parameters"]) == {"k": 1.92e6}
        assert f["case_1/strain_energy"].shape == (2, 4)


def test_force_decks_reproduce_the_strain_energies(archive_dir):
    out, _ = archive_dir
    files = export(out, "bdf")
    assert len(files) == 2
    deck = read_bdf([EXAMPLES / "mx_forebody_a.bdf", files[1]])
    sids = sorted(deck.load_sets)[-4:]  # the four slipper load sets appended to the deck's own
    slippers = slipper_constraints({"F1": 61, "F2": 63, "A1": 11, "A2": 13})
    energies = sorted(solve_static(deck, load_set=sid, constrained=slippers).total_strain_energy for sid in sids)
    # The first realization's four slipper cases, as the study computed them (½ Pᵀ G P).
    with h5py.File(export(out, "hdf5")[0]) as f:
        expected = sorted(f["case_1/strain_energy"][0].tolist())
    assert energies == pytest.approx(expected, rel=1e-9)


def test_a_study_id_is_found_in_the_archive_sledyne_data_dir_names(archive_dir, tmp_path):
    """``sledyne report ID`` and ``sledyne export ID`` open SLEDYNE_DATA_DIR without --out, as
    ``sledyne study`` writes there (and the service's commands use it)."""
    import os

    out, doc = archive_dir
    env = {**os.environ, "SLEDYNE_DATA_DIR": str(out)}
    run = dict(capture_output=True, text=True, cwd=tmp_path, env=env)  # no ./sledyne-data here
    report = subprocess.run([sys.executable, "-m", "cli", "report", str(doc["study"]), "--json"], **run)
    assert report.returncode == 0, report.stderr
    assert json.loads(report.stdout)["study"] == doc["study"]
    exported = subprocess.run(
        [sys.executable, "-m", "cli", "export", str(doc["study"]), "--format", "csv", "-o", str(tmp_path / "t.csv")],
        **run,
    )
    assert exported.returncode == 0, exported.stderr
    assert pacsv.read_csv(tmp_path / "t.csv").num_rows == 4
