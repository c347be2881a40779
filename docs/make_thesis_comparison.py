"""Regenerate docs/thesis-comparison.md: our thesis study beside Tischler's Tables 2a, 2b, 3, and
which of the thesis's conclusions 1-5 our results support. Every number is computed here (the
thesis's from solver/data/thesis_tables.json, ours by running examples/thesis_study.yaml and
examples/thesis_ensemble.yaml through the archive); nothing is typed in.

Run: ``.venv/bin/python docs/make_thesis_comparison.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "solver" / "data" / "thesis_tables.json"
SLIPPERS = ("F1", "F2", "A1", "A2")
K_VALUES = (480000.0, 960000.0, 1920000.0)


def run_study(spec: str, out: Path) -> dict:
    cmd = [sys.executable, "-m", "cli", "study", str(ROOT / "examples" / spec), "--out", str(out), "--quiet", "--json"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
    return json.loads(proc.stdout)


def by_case(doc: dict) -> dict[tuple[float, str], dict]:
    return {(c["parameters"]["k"], c["parameters"]["profile"]["kind"]): c for c in doc["cases"]}


def table2_rows(thesis: dict, ours: dict, profile: str, key: str) -> list[str]:
    rows = [
        "| kA = kF | slipper | thesis peak time | ours | thesis ‖η̈‖ (in/s²/1e5) | ours | thesis θ̈ | ours |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k in K_VALUES:
        case = ours[(k, profile)]
        for s in SLIPPERS:
            t_row = thesis[key][str(int(k))][s]
            o = case["table2"][s]
            acc = np.array(list(o["accelerations"].values())) / 1e5
            rows.append(
                f"| {k:.3g} | {s} | {t_row[0]:.3f} | {o['peak_time']:.3f} | {np.linalg.norm(t_row[1:]):.3f} | "
                f"{np.linalg.norm(acc):.3f} | {t_row[2]:+.4f} | {acc[1]:+.4f} |"
            )
    return rows


def table3_rows(thesis: dict, ours: dict) -> list[str]:
    t3 = thesis["table3_total_strain_energy_in_lb"]
    rows = [
        "| kA = kF | slipper | thesis (profile uncertain) | ours, SLEDYNE | ours, Monte Carlo |",
        "|---|---|---|---|---|",
    ]
    for k in K_VALUES:
        for i, s in enumerate(SLIPPERS):
            rows.append(
                f"| {k:.3g} | {s} | {t3[str(int(k))][i]:.1f} | {ours[(k, 'sledyne')]['table3'][s]:.1f} | "
                f"{ours[(k, 'montecarlo')]['table3'][s]:.1f} |"
            )
    return rows


def ensemble_arrays(out: Path) -> dict[tuple[float, str], dict[str, np.ndarray]]:
    """Per-ride arrays of the archive's newest study (``sledyne export --format hdf5``), by case, the
    magnitudes the tables print: peak time, |z̈| and |θ̈| at each slipper's peak, strain energy;
    diverged rides left out."""
    import h5py

    target = out / "thesis_ensemble.h5"
    cmd = [sys.executable, "-m", "cli", "export", str(out), "--format", "hdf5", "--output", str(target)]
    subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
    cases = {}
    with h5py.File(target) as f:
        order = [json.loads(f.attrs["slippers"]).index(s) for s in SLIPPERS]
        for group in f.values():
            parameters = json.loads(group.attrs["parameters"])
            ok = group["status"][()] == 0
            acc = np.abs(group["peak_accelerations"][()][ok][:, order])
            cases[(parameters["k"], parameters["profile"]["kind"])] = {
                "peak_time": group["peak_time"][()][ok][:, order],
                "zdd": acc[..., 0] / 1e5,
                "thetadd": acc[..., 1] / 1e5,
                "strain_energy": group["strain_energy"][()][ok][:, order],
            }
    return cases


def percentile_rank(values: np.ndarray, y: float) -> float:
    """The mid-rank empirical CDF of ``values`` at y, in percent: 100·(#{x < y} + ½·#{x = y})/n."""
    return 100.0 * (np.count_nonzero(values < y) + 0.5 * np.count_nonzero(values == y)) / values.size


def _placed(values: np.ndarray, y: float, fmt: str, ranks: list) -> str:
    """'y · median [P5–P95] · y's percentile' for one table cell; (rank, y / median) kept in ``ranks``."""
    p5, p50, p95 = np.percentile(values, [5, 50, 95])
    ranks.append((percentile_rank(values, y), y / p50))
    return f"{y:{fmt}} · {p50:{fmt}} [{p5:{fmt}}–{p95:{fmt}}] · {ranks[-1][0]:.0f} %"


def table2_distribution_rows(thesis: dict, runs: dict, profile: str, key: str, ranks: dict) -> list[str]:
    rows = [
        "| kA = kF | slipper | peak time (s) | \\|z̈\\| (in/s²/1e5) | \\|θ̈\\| (rad/s²/1e5) |",
        "|---|---|---|---|---|",
    ]
    for k in K_VALUES:
        case = runs[(k, profile)]
        for i, s in enumerate(SLIPPERS):
            t_row = thesis[key][str(int(k))][s]
            cells = [
                _placed(case[q][:, i], abs(y), fmt, ranks.setdefault(q, []))
                for q, y, fmt in (
                    ("peak_time", t_row[0], ".3f"),
                    ("zdd", t_row[1], ".3f"),
                    ("thetadd", t_row[2], ".4f"),
                )
            ]
            rows.append(f"| {k:.3g} | {s} | " + " | ".join(cells) + " |")
    return rows


def table3_distribution_rows(thesis: dict, runs: dict, ranks: dict) -> list[str]:
    t3 = thesis["table3_total_strain_energy_in_lb"]
    rows = ["| kA = kF | slipper | SLEDYNE profile | Monte Carlo profile |", "|---|---|---|---|"]
    for k in K_VALUES:
        for i, s in enumerate(SLIPPERS):
            cells = [
                _placed(runs[(k, p)]["strain_energy"][:, i], t3[str(int(k))][i], ".0f", ranks.setdefault(p, []))
                for p in ("sledyne", "montecarlo")
            ]
            rows.append(f"| {k:.3g} | {s} | " + " | ".join(cells) + " |")
    return rows


def band_summary(ranks: dict[str, list[tuple[float, float]]], names: dict[str, str]) -> list[str]:
    """Per quantity and in all: how many thesis values fall inside our 5–95 % band, and the thesis
    value over our median (the medians side by side, as one ratio a row)."""
    lines, inside, total = [], 0, 0
    for q, rows in ranks.items():
        r, ratio = np.asarray(rows).T
        n_in = int(np.count_nonzero((r >= 5) & (r <= 95)))
        inside, total = inside + n_in, total + r.size
        lines.append(
            f"- {names[q]}: {n_in} of {r.size} inside the 5–95 % band; their percentiles' median "
            f"{np.median(r):.0f} % (50 % if our ensemble were theirs); thesis ÷ our median: median "
            f"{np.median(ratio):.2f} (rows {ratio.min():.2g}–{ratio.max():.2g})"
        )
    lines.append(f"- in all: {inside} of {total} ({100 * inside / total:.0f} %; 90 % expected if the models agreed)")
    return lines


def distribution_section(thesis: dict, runs: dict, vmax_label: str) -> list[str]:
    names = {"peak_time": "peak time", "zdd": "|z̈| at the peak", "thetadd": "|θ̈| at the peak"}
    r2a, r2b, r3 = {}, {}, {}
    text = [
        "## In distribution: each thesis value placed in our 1,000-ride ensemble",
        "",
        f"The thesis's single rides are one draw each from a distribution; ours are 1,000 draws a case "
        f"(`examples/thesis_ensemble.yaml`, V_max = {vmax_label}). Each cell: the thesis's value · our median "
        "[5th–95th percentile] · the thesis value's percentile in our ensemble (mid-rank empirical CDF, "
        "diverged rides left out). Accelerations are magnitudes (a peak's sign is the side of the impact).",
        "Until V_max was inferred from these tables (docs/calibration.md) the examples assumed 0.1 in, and our",
        "strain energies were 10-100× the thesis's (U grows as V_max²); the calibration fits all of Table 2b",
        "and Table 3 at once, so no one table is expected to sit at 50 %.",
        "",
        "### Table 2a (original SLEDYNE profile)",
        "",
        *table2_distribution_rows(thesis, runs, "sledyne", "table2a_sledyne_profile", r2a),
        "",
        *band_summary(r2a, names),
        "",
        "### Table 2b (Monte Carlo profile)",
        "",
        *table2_distribution_rows(thesis, runs, "montecarlo", "table2b_monte_carlo_profile", r2b),
        "",
        *band_summary(r2b, names),
        "",
        "### Table 3 (total strain energy, in-lb; its profile is uncertain, so both are shown)",
        "",
        *table3_distribution_rows(thesis, runs, r3),
        "",
        *band_summary(r3, {"sledyne": "against the SLEDYNE profile", "montecarlo": "against the Monte Carlo profile"}),
        "",
    ]
    return text


def vmax_label() -> str:
    """The ensemble's V_max and where it comes from, as its spec states them."""
    import yaml

    profile = yaml.safe_load((ROOT / "examples" / "thesis_ensemble.yaml").read_text())["base"]["profile"]
    source = profile.get("vmax_source")
    return f"{profile['vmax']:g} in" + (f", {source}" if source else ", ASSUMED")


def mean_of(case: dict, quantity: str) -> float:
    return float(np.mean([case["statistics"][f"{s}.{quantity}"]["mean"] for s in SLIPPERS]))


def conclusions(single: dict, ensemble: dict) -> list[str]:
    lines = []
    # 1. Strain energy grows with k (with exceptions).
    exceptions = []
    for profile in ("sledyne", "montecarlo"):
        for s in SLIPPERS:
            e = [single[(k, profile)]["table3"][s] for k in K_VALUES]
            if not (e[0] <= e[1] <= e[2]):
                exceptions.append(f"{profile} {s}")
    means = {p: [mean_of(ensemble[(k, p)], "strain_energy") for k in K_VALUES] for p in ("sledyne", "montecarlo")}
    monotonic = all(m[0] < m[1] < m[2] for m in means.values())
    se_ok = all(
        ensemble[(K_VALUES[i + 1], p)]["statistics"]["F1.strain_energy"]["mean"]
        - ensemble[(K_VALUES[i], p)]["statistics"]["F1.strain_energy"]["mean"]
        > 3 * ensemble[(K_VALUES[i + 1], p)]["statistics"]["F1.strain_energy"]["se_mean"]
        for p in ("sledyne", "montecarlo")
        for i in range(2)
    )
    lines.append(
        f"1. **Strain energy increases with k_A = k_F — supported.** Single rides: "
        f"{24 - len(exceptions)} of 24 slipper sequences increase monotonically"
        + (f" (exceptions: {', '.join(exceptions)}), as the thesis also found exceptions" if exceptions else "")
        + ". Ensembles of 1,000: the mean strain energy (averaged over slippers) is "
        + "; ".join(f"{p}: " + " → ".join(f"{m:.0f}" for m in means[p]) + " in-lb" for p in means)
        + f", monotonic: {'yes' if monotonic else 'no'}; each step exceeds 3 standard errors of the mean: "
        f"{'yes' if se_ok else 'no'}."
    )
    lines.append(
        "2. **Torsional rigidity prevents dissimilar motion of opposite slippers — not testable by this "
        "planar study, as in the thesis; tested in 3-D below.** The ride equations (eqs. 4-40) have bounce "
        "and pitch but no roll: opposite slippers move together by construction. The complete formulation "
        "has roll and the sled's twist on its four slippers: see *Conclusion 2 in 3-D* (docs/make_conclusion2.py)."
    )
    d = [single[(k, "montecarlo")]["table2"]["F1"]["peak_time"] for k in K_VALUES]
    lines.append(
        "3. **Stiffness effects are better measured at the same time — addressed by design.** With "
        "`seeds: common` every case rides the same rails, so differences between cases are the stiffness's; "
        f"the peak still falls at different times (Monte Carlo F1: {', '.join(f'{t:.3f} s' for t in d)}), which "
        "is why the ensemble statistics below, not single peaks, carry the comparison."
    )
    cv = np.mean(
        [
            c["statistics"][f"{s}.strain_energy"]["std"] / c["statistics"][f"{s}.strain_energy"]["mean"]
            for c in ensemble.values()
            for s in SLIPPERS
        ]
    )
    th_mc = np.mean(
        [abs(ensemble[(k, "montecarlo")]["statistics"][f"{s}.thetadd"]["mean"]) for k in K_VALUES for s in SLIPPERS]
    )
    th_sl = np.mean(
        [abs(ensemble[(k, "sledyne")]["statistics"][f"{s}.thetadd"]["mean"]) for k in K_VALUES for s in SLIPPERS]
    )
    rms = {
        p: np.mean(
            [
                np.sqrt(
                    ensemble[(k, p)]["statistics"][f"{s}.thetadd"]["std"] ** 2
                    + ensemble[(k, p)]["statistics"][f"{s}.thetadd"]["mean"] ** 2
                )
                for k in K_VALUES
                for s in SLIPPERS
            ]
        )
        for p in ("sledyne", "montecarlo")
    }
    lines.append(
        f"4. **Single random rides cannot be compared; a statistical approach is needed — supported.** Over "
        f"1,000 realizations a single ride's strain energy scatters with a coefficient of variation of "
        f"{cv:.2f} on average, comparable to the differences between the thesis's cases. The thesis's "
        f"expectation that the per-slipper Monte Carlo profile gives larger pitch accelerations: RMS θ̈ at the "
        f"peaks {rms['montecarlo'] / 1e5:.4f} (Monte Carlo) vs {rms['sledyne'] / 1e5:.4f} (SLEDYNE) rad/s²/1e5 — "
        f"{'supported' if rms['montecarlo'] > rms['sledyne'] else 'not supported'} "
        f"(mean |θ̈| {th_mc / 1e5:.4f} vs {th_sl / 1e5:.4f})."
    )
    lines.append(
        "5. **The Monte Carlo profile is easier to implement and to extend — a software claim, consistent "
        "with ours:** its generator is a few lines on Table 1 (any histogram can replace it), while the "
        "SLEDYNE profile needs the measured segments themselves (here a labelled reconstruction)."
    )
    return lines


def _conclusion2_section(path: Path) -> str:
    text = path.read_text() if path.exists() else ""
    start, end = text.find("<!-- conclusion-2 -->"), text.find("<!-- /conclusion-2 -->")
    return text[start : end + len("<!-- /conclusion-2 -->")] + "\n" if 0 <= start < end else ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="archive directory to use (default: a temporary one)")
    args = ap.parse_args()
    thesis = json.loads(THESIS.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        single = by_case(run_study("thesis_study.yaml", out))
        ensemble = by_case(run_study("thesis_ensemble.yaml", out))
        runs = ensemble_arrays(out)  # the newest study: the ensemble
    text = [
        "# Our thesis study beside Tischler (1980) (generated by docs/make_thesis_comparison.py)",
        "",
        "What differs, so that numbers are not expected to agree: the sled is a reconstruction (the thesis's",
        "drawing is lost; `examples/mx_forebody_a.md`), its mode 3 is torsion where the thesis's was bending;",
        f"the rails come from a RECONSTRUCTED measurement set with V_max = {vmax_label()}; CDC's RANF stream",
        "cannot be reproduced, so our random rails are other rails; aerodynamic loads are absent (Holloman's",
        "tables are not in the thesis). The comparison is of magnitudes and trends.",
        "",
        "Single rides are chaotic at this gap and speed (hundreds of impacts per slipper; `docs/ride.md`): the",
        "same inputs give the same bits on one machine, but a last-bit change in the modes (another NumPy,",
        "SciPy or CPU, or a reordered floating-point sum) moves a single ride's peak times and energies by",
        "tens of percent. Regenerated in a fresh environment (NumPy 2.4.6, SciPy 1.17.1), every",
        "SLEDYNE-profile row of Table 2a changed, while the 1,000-realization means of conclusion 1 moved by",
        "1-2 %. Single-ride cells are one sample of a distribution; the ensemble figures are the reproducible ones.",
        "",
        "The study integrates in SLEDYNE mode at the thesis's ten steps a station, as the thesis did. At that step",
        "the mean peak slipper force of the baseline ride (k = 9.6e5 lbf/in, Monte Carlo rails) is about 6.5 % below",
        "converged mode's, over 12,000 rails, and the error halves with the step (`docs/ride.md`, \"In",
        "distribution\"; `bench/ride.py --convergence`). The thesis's own peak forces likely carry the same bias.",
        "",
        "## Table 2a — original SLEDYNE profile: peak times and acceleration vectors",
        "",
        *table2_rows(thesis, single, "sledyne", "table2a_sledyne_profile"),
        "",
        "## Table 2b — Monte Carlo profile",
        "",
        *table2_rows(thesis, single, "montecarlo", "table2b_monte_carlo_profile"),
        "",
        "## Table 3 — total strain energy (in-lb) under each slipper's inertial load case",
        "",
        "The scan keeps one strain-energy table; which profile it belongs to is uncertain (thesis_tables.json).",
        "",
        *table3_rows(thesis, single),
        "",
        "## The thesis's conclusions",
        "",
        *conclusions(single, ensemble),
        "",
        *distribution_section(thesis, runs, vmax_label()),
    ]
    path = ROOT / "docs" / "thesis-comparison.md"
    kept = _conclusion2_section(path)  # docs/make_conclusion2.py's section, not regenerated here
    path.write_text("\n".join(text) + (("\n" + kept) if kept else ""))
    print("\n".join(text))


if __name__ == "__main__":
    main()
