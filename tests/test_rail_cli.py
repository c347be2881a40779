"""``sledyne profile``: CSV columns, summary statistics and checks, user errors."""

import argparse
import csv
import json

import numpy as np
import pytest

from cli import main as cli_main
from cli import profile as cli_profile
from cli.main import UserError


def run(argv):
    parser = argparse.ArgumentParser(prog="sledyne")
    cli_profile.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["profile", *argv])
    return args.run(args)


def test_registered_in_the_command_list():
    assert "profile" in cli_main.COMMANDS


def test_sledyne_csv_and_summary(tmp_path, capsys):
    out = tmp_path / "rails.csv"
    assert (
        run(
            [
                "--kind",
                "sledyne",
                "--vmax",
                "0.1",
                "--velocity",
                "24000",
                "--duration",
                "2.001",
                "--seed",
                "1",
                "--csv",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert r["n_stations"] == 4923
    assert r["tracks"] == ["right", "left"]
    assert r["seed"] == {"entropy": 1, "spawn_key": []}
    assert set(r["statistics"]["right"]) == {"count", "mean", "std", "min", "max"}
    assert r["checks"]["segment_draws"]["draws"] == sum(
        len(s) for s in r["checks"]["segments_first_realization"].values()
    )
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["station", "right", "left"]
    assert len(rows) == 4924
    assert float(rows[2][0]) == pytest.approx(49224 / 4923)
    assert any("RECONSTRUCTED" in n for n in r["notes"])


def test_montecarlo_histogram_check_and_slipper_columns(tmp_path, capsys):
    out = tmp_path / "mc.csv"
    assert run(["--kind", "montecarlo", "--seed", "3", "--realizations", "6", "--csv", str(out), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    h = r["checks"]["histogram"]
    assert sum(h["observed"]) == 6 * 4 * 4923
    assert 0.0 <= h["p_value"] <= 1.0
    assert any("ASSUMPTION" in n for n in r["notes"])  # no --vmax: the assumed value, said so
    assert next(csv.reader(out.open())) == ["station", "F1", "F2", "A1", "A2"]


def test_montecarlo_rail_text_output(capsys):
    assert (
        run(["--kind", "montecarlo", "--vmax", "0.2", "--seed", "3", "--correlation", "rail", "--stations", "1000"])
        == 0
    )
    text = capsys.readouterr().out
    assert "tracks right, left" in text
    assert "chi2" in text
    assert "VAL +0.7" in text


def test_psd_check_in_summary(capsys):
    assert run(["--kind", "psd", "--fra-class", "4", "--seed", "1", "--realizations", "20", "--json"]) == 0
    p = json.loads(capsys.readouterr().out)["checks"]["psd"]
    assert p["variance_ratio"] == pytest.approx(1.0, abs=0.1)
    assert p["welch_fraction_inside"] > 0.8


def test_measured_from_file(tmp_path, capsys):
    f = tmp_path / "s.csv"
    x = np.linspace(0, 60_000, 601)
    f.write_text("station,right,left\n" + "\n".join(f"{a},{np.sin(a / 900)},0" for a in x) + "\n")
    assert run(["--kind", "measured", "--input", str(f), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["kind"] == "measured"
    assert r["seed"] is None
    assert r["n_stations"] == 4923


def test_spec_file(tmp_path, capsys):
    f = tmp_path / "spec.yaml"
    f.write_text("kind: psd\nfra_class: 6\nseed: 9\ncoherence: 0.5\n")
    assert run(["--spec", str(f), "--stations", "2000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["spec"]["coherence"] == 0.5


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--kind", "psd"], "--fra-class"),
        (["--kind", "measured"], "--input"),
        (["--kind", "sledyne", "--vmax", "-1"], "vmax"),
        (["--kind", "sledyne", "--velocity", "100"], "both --velocity and --duration"),
        (["--kind", "sledyne", "--velocity", "1", "--duration", "1", "--stations", "9"], "either"),
        (["--kind", "montecarlo", "--realizations", "0"], "--realizations"),
        (["--kind", "psd", "--fra-class", "2", "--wavelength-min", "1"], "two station spacings"),
    ],
)
def test_user_errors(argv, message):
    with pytest.raises(UserError, match=message):
        run(argv)


def test_bad_measured_file_is_a_user_error(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("station,right,left\n0,0,0\n5,nan,0\n")
    with pytest.raises(UserError, match="line 3: right is nan"):
        run(["--kind", "measured", "--input", str(f)])
