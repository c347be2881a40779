"""Reading an accelerometer CSV (solver/environment/records.py): columns by header, uniform
sampling refused or resampled when asked, and the conversion to g by the unit systems' standard
gravity (solver/units.py: g = 9.80665 m/s² in each length unit), exact to rounding."""

import numpy as np
import pytest

from solver.environment.records import RecordError, acceleration_units, read_record, to_g


def write_csv(path, t, columns: dict, header=None):
    names = header or ["time", *columns]
    lines = ["# a comment line, then a blank one", "", ",".join(names)]
    lines += [",".join(f"{v:.12g}" for v in row) for row in zip(t, *columns.values(), strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_to_g_uses_standard_gravity_of_each_unit_system():
    assert to_g(9.80665, "m/s^2") == pytest.approx(1.0, rel=1e-15)
    assert to_g(9806.65, "mm/s^2") == pytest.approx(1.0, rel=1e-15)
    assert to_g(9.80665 / 0.0254, "in/s^2") == pytest.approx(1.0, rel=1e-15)
    assert to_g(9.80665 / 0.3048, "ft/s^2") == pytest.approx(1.0, rel=1e-15)
    assert to_g(3.0, "g") == 3.0
    assert set(acceleration_units()) == {"g", "in/s^2", "ft/s^2", "m/s^2", "mm/s^2"}
    with pytest.raises(RecordError, match="unknown acceleration unit 'km/h'"):
        to_g(1.0, "km/h")


def test_reads_the_named_channel_without_converting(tmp_path):
    t = np.arange(100) / 2000.0
    a = np.sin(2 * np.pi * 50 * t) * 386.0
    path = write_csv(tmp_path / "r.csv", t, {"x": a, "z": -a})
    r = read_record(path, "z", "in/s^2")
    assert r.unit == "in/s^2" and r.sample_rate == pytest.approx(2000.0, rel=1e-12)
    np.testing.assert_allclose(r.values, -a, rtol=1e-11)  # as written: no conversion on reading
    g = r.in_g()
    assert g.unit == "g"
    np.testing.assert_allclose(g.values, -a / (9.80665 / 0.0254), rtol=1e-11)


def test_named_time_column_and_bad_names(tmp_path):
    t = np.arange(10) / 100.0
    path = write_csv(tmp_path / "r.csv", t, {"a": t}, header=["ch", "t_s"])  # the channel first
    assert read_record(path, "ch", "g", time_column="t_s").sample_rate == pytest.approx(100.0)
    with pytest.raises(RecordError, match=r"no column 'nope'.*'ch', 't_s'"):
        read_record(path, "nope", "g", time_column="t_s")
    with pytest.raises(RecordError, match="is the time column"):
        read_record(path, "ch", "g")


def test_non_uniform_time_is_refused_naming_column_and_line(tmp_path):
    t = np.arange(50) / 1000.0
    t[20:] += 0.0005  # one step half a sample too long: file line 3 + 21 (comment, blank, header)
    path = write_csv(tmp_path / "r.csv", t, {"a": np.ones(50)})
    with pytest.raises(RecordError, match=r"line 24, column 'time': non-uniform sampling"):
        read_record(path, "a", "g")
    r = read_record(path, "a", "g", resample=True)
    assert r.values.size == 50 and any("resampled" in n for n in r.notes)


def test_resampling_interpolates_onto_the_mean_step(tmp_path):
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.4])
    path = write_csv(tmp_path / "r.csv", t, {"a": 10 * t})  # a straight line stays straight
    r = read_record(path, "a", "g", resample=True)
    np.testing.assert_allclose(r.values, 10 * np.arange(5) * 0.1, rtol=1e-12)


def test_bad_cells_and_rows_name_the_line(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("time,a\n0,1\n0.001,x\n")
    with pytest.raises(RecordError, match=r"line 3, column 'a': 'x' is not a finite number"):
        read_record(path, "a", "g")
    path.write_text("time,a\n0,1\n0.001\n")
    with pytest.raises(RecordError, match="line 3: 1 fields, the header has 2"):
        read_record(path, "a", "g")
    with pytest.raises(RecordError, match="cannot read"):
        read_record(tmp_path / "missing.csv", "a", "g")
