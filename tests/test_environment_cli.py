"""``sledyne psd`` and ``sledyne srs`` on a generated accelerometer CSV: the JSON documents' keys and
values, the plain tables, and user errors (exit 2, one message naming the problem).

The CSV holds a 2 g sine at 100 Hz written in m/s² (20 kHz, 1 s): the PSD's overall rms must be
A/√2 (within 1e-4: a whole number of cycles, Hann leakage stays inside the record) and the
1/3-octave band around 100 Hz must hold it (1e-4); the SRS at 100 Hz, Q = 10, must be
A·Q·√(1 + 1/Q²) within 3e-4 (as in tests/test_environment_srs.py)."""

import json
import math

import numpy as np
import pytest

from cli import main as cli_main

FS, F0, A_G = 20_000.0, 100.0, 2.0
G_M_S2 = 9.80665


@pytest.fixture
def sine_csv(tmp_path):
    t = np.arange(round(FS)) / FS
    a = A_G * G_M_S2 * np.sin(2 * np.pi * F0 * t)
    path = tmp_path / "ride.csv"
    rows = "\n".join(f"{ti:.10f},{ai:.12g},{-ai:.12g}" for ti, ai in zip(t, a, strict=True))
    path.write_text("time,sled_x,sled_z\n" + rows + "\n")
    return path


def sledyne(argv, capsys):
    code = cli_main.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_registered():
    assert {"psd", "srs"} <= set(cli_main.COMMANDS)


def test_psd_json(sine_csv, capsys):
    code, out, _ = sledyne(["psd", str(sine_csv), "--column", "sled_z", "--units", "m/s^2", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert doc["unit"] == "g" and doc["input_unit"] == "m/s^2" and doc["samples"] == 20_000
    assert doc["sample_rate_hz"] == pytest.approx(FS, rel=1e-9)
    st = doc["settings"]
    assert (st["window"], st["segment_s"], st["segment_samples"], st["overlap"]) == ("hann", 0.2, 4000, 0.5)
    assert (st["resolution_hz"], st["averages"], st["detrend"], st["density_unit"]) == (5.0, 9, "constant", "g^2/Hz")
    assert len(doc["frequency_hz"]) == len(doc["psd"]) == 2001
    assert doc["grms"] == pytest.approx(A_G / math.sqrt(2), rel=1e-4)
    band = next(b for b in doc["bands"] if b["lo_hz"] < F0 < b["hi_hz"])
    assert band["grms"] == pytest.approx(A_G / math.sqrt(2), rel=1e-4)
    assert doc["notes"] == []


def test_psd_settings_from_the_command_line(sine_csv, capsys):
    argv = ["psd", str(sine_csv), "--column", "sled_x", "--segment", "0.5", "--overlap", "0.25", "--window", "hamming"]
    code, out, _ = sledyne([*argv, "--json"], capsys)
    st = json.loads(out)["settings"]
    assert code == 0 and (st["segment_samples"], st["overlap_samples"], st["window"]) == (10_000, 2500, "hamming")
    assert st["resolution_hz"] == 2.0 and st["averages"] == 1 + 10_000 // 7500
    notes = json.loads(out)["notes"]
    assert notes[0] == "units: g (assumed: --units not given)"


def test_psd_plain_table(sine_csv, capsys):
    code, out, _ = sledyne(["psd", str(sine_csv), "--column", "sled_x", "--units", "m/s^2"], capsys)
    assert code == 0
    assert f"overall {A_G / math.sqrt(2):.4f}" in out and "g rms" in out and "Δf = 5 Hz, 9 averages" in out


def test_srs_json(sine_csv, capsys):
    argv = ["srs", str(sine_csv), "--column", "sled_x", "--units", "m/s^2", "--fmin", "100", "--fmax", "400"]
    code, out, _ = sledyne([*argv, "--octave", "3", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    st = doc["settings"]
    assert (st["q"], st["damping"], st["octave"], st["residual"]) == (10.0, 0.05, 3, True)
    assert st["residual_s"] == pytest.approx(0.01)  # one period of the lowest natural frequency
    np.testing.assert_allclose(doc["frequency_hz"], 100 * 2 ** (np.arange(7) / 3), rtol=1e-14)
    assert doc["maximax"][0] == pytest.approx(A_G * 10 * math.sqrt(1 + 1 / 100), rel=3e-4)
    assert doc["positive"][0] == pytest.approx(doc["negative"][0], rel=1e-3)
    assert doc["grms"] == pytest.approx(A_G / math.sqrt(2), rel=1e-6)
    assert doc["notes"] == []


def test_srs_defaults_and_plain_table(sine_csv, capsys):
    code, out, _ = sledyne(["srs", str(sine_csv), "--column", "sled_x", "--units", "m/s^2", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["settings"]["fmax_hz"] == FS / 10 and doc["frequency_hz"][0] == 10.0
    code, out, _ = sledyne(["srs", str(sine_csv), "--column", "sled_x", "--units", "m/s^2", "--no-residual"], capsys)
    assert code == 0 and "Q = 10 (ζ = 0.05), 1/12 octave, primary only" in out and "g rms" in out


def test_bad_column_is_a_user_error_naming_it(sine_csv, capsys):
    for command in ("psd", "srs"):
        code, out, err = sledyne([command, str(sine_csv), "--column", "sled_y"], capsys)
        assert code == 2 and out == ""
        assert err.startswith(f"sledyne {command}: error:") and "'sled_y'" in err and "'sled_z'" in err
        assert len(err.strip().splitlines()) == 1


def test_non_uniform_time_is_a_user_error(tmp_path, capsys):
    path = tmp_path / "gap.csv"
    path.write_text("time,a\n" + "\n".join(f"{0.001 * i + (0.004 if i > 5 else 0)},1.0" for i in range(20)) + "\n")
    code, _, err = sledyne(["psd", str(path), "--column", "a"], capsys)
    assert code == 2 and "line 8, column 'time': non-uniform sampling" in err
    code, out, _ = sledyne(["psd", str(path), "--column", "a", "--resample", "--json"], capsys)
    assert code == 0 and any("resampled" in n for n in json.loads(out)["notes"])


def test_natural_frequency_at_nyquist_is_refused(sine_csv, capsys):
    code, _, err = sledyne(["srs", str(sine_csv), "--column", "sled_x", "--fmax", "12000"], capsys)
    assert code == 2 and "half the sample rate" in err
    code, out, _ = sledyne(["srs", str(sine_csv), "--column", "sled_x", "--fmax", "4000", "--json"], capsys)
    assert code == 0 and any("fs/10" in n for n in json.loads(out)["notes"])
