"""A study's summary tables: the thesis's layout (Tables 2a/2b, 3a/3b) and ensemble distributions.

Inputs are plain data — each case's axis values and per-realization arrays (see
``solver.study.ensemble.ARRAYS``) — so the CLI, the API and the viewer format the same tables.

Thesis layout (Tischler 1980, §V): Table 2 lists, per slipper stiffness k_A = k_F and slipper
(F1, F2, A1, A2), the time of the slipper's peak dynamic force and the acceleration vector
(z̈, θ̈, q̈1…q̈k) then, in in/s²/10⁵ (the model's length/s²/10⁵ for other unit systems);
"a" for the original SLEDYNE profile, "b" for Monte Carlo. Table 3 lists the total strain energy
of the sled under each slipper's inertial load case. With more than one realization per case
the tables give distributions instead (mean, std, percentiles, max, a Gumbel return level and
the standard errors), the statistical comparison the thesis's conclusion 4 asked for.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

from solver.study.statistics import ensemble_statistics, summarize
from solver.units import unit_system

THESIS_SLIPPER_ORDER = ("F1", "F2", "A1", "A2")
ACCELERATION_SCALE = 1.0e5  # Table 2: accelerations / 10⁵
PROFILE_TABLE_LETTER = {"sledyne": "a", "montecarlo": "b"}


@dataclass
class CaseData:
    index: int
    parameters: dict
    arrays: Mapping[str, np.ndarray]  # a dict, or a CaseSummary for a case too large to hold


@dataclass(eq=False)
class CaseSummary(Mapping):
    """A case's per-realization arrays too large to hold (a 10⁶-ride study): its counts and the
    statistics of every quantity computed beforehand from a stream (``solver.study.streaming``),
    and each array on demand from ``load`` (an export reads one at a time; the last one is kept)."""

    realizations: int
    diverged: int
    names: tuple[str, ...]  # the chunk arrays' names (ensemble.ARRAYS)
    load: Callable[[str], np.ndarray] = field(repr=False)
    statistics: dict = field(default_factory=dict, repr=False)  # {quantity: EnsembleStatistics}
    _last: tuple = field(default=(), repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(name)
        if not self._last or self._last[0] != name:
            self._last = (name, self.load(name))
        return self._last[1]

    def __contains__(self, name) -> bool:
        return name in self.names

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def realizations_of(case: CaseData) -> int:
    a = case.arrays
    return a.realizations if isinstance(a, CaseSummary) else len(a.get("status", []))


def _quantities(slippers: list[str], dof_names: list[str], names) -> list[tuple[str, str, tuple[int, ...]]]:
    """Every peak quantity the statistics summarize, in their order: (its name, the chunk array it
    is read from, its index in that array after the realization's), given the arrays' names."""
    out = [("max_node_acceleration", "max_node_acceleration", ())]
    for s, name in enumerate(slippers):
        out += [(f"{name}.peak_force", "peak_force", (s,)), (f"{name}.strain_energy", "strain_energy", (s,))]
        out += [(f"{name}.{extra}", extra, (s,)) for extra in ("peak_vertical_force", "peak_lateral_force")
                if extra in names]  # fmt: skip  # the 3-D ride's directions
        out += [(f"{name}.{dof}dd", "peak_accelerations", (s, d)) for d, dof in enumerate(dof_names)]
    return out


def statistics_names(slippers: list[str], dof_names: list[str], names) -> list[str]:
    """The quantities ``quantity_statistics`` summarizes, in its order, given the arrays' names."""
    return [quantity for quantity, _, _ in _quantities(slippers, dof_names, names)]


def label(value) -> str:
    """An axis value as a short label: a profile by its kind, numbers compactly."""
    if isinstance(value, dict):
        return str(value.get("kind", json.dumps(value, sort_keys=True)))
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _slipper_order(slippers: list[str]) -> list[int]:
    known = [s for s in THESIS_SLIPPER_ORDER if s in slippers]
    return [slippers.index(s) for s in known + [s for s in slippers if s not in known]]


def quantity_statistics(case: CaseData, slippers: list[str], dof_names: list[str]) -> dict[str, dict]:
    """Ensemble statistics (as dicts) of every peak quantity of one case."""
    a = case.arrays
    table = {q: a[array][(slice(None), *index)] for q, array, index in _quantities(slippers, dof_names, a)}
    return {name: st.as_dict() for name, st in summarize(table).items()}


def tables_document(cases: list[CaseData], slippers: list[str], dof_names: list[str], units: str) -> dict:
    """Everything the tables show, as JSON-able data (``sledyne study --json``, the API)."""
    out = {"units": units, "slippers": slippers, "dof_names": dof_names, "cases": []}
    for case in cases:
        if isinstance(case.arrays, CaseSummary):  # statistics streamed beforehand
            a = case.arrays
            statistics = {name: st.as_dict() for name, st in a.statistics.items()}
            out["cases"].append({"index": case.index, "parameters": case.parameters, "realizations": a.realizations,
                                 "diverged": a.diverged, "statistics": statistics})  # fmt: skip
            continue
        if not case.arrays:
            out["cases"].append({"index": case.index, "parameters": case.parameters, "realizations": 0})
            continue
        a = case.arrays
        entry = {
            "index": case.index,
            "parameters": case.parameters,
            "realizations": len(a["status"]),
            "diverged": int((a["status"] != 0).sum()),
            "statistics": quantity_statistics(case, slippers, dof_names),
        }
        if len(a["status"]) == 1:
            entry["table2"] = {
                name: {
                    "peak_time": float(a["peak_time"][0, s]),
                    "peak_force": float(a["peak_force"][0, s]),
                    "accelerations": {dof: float(a["peak_accelerations"][0, s, d]) for d, dof in enumerate(dof_names)},
                }
                for s, name in enumerate(slippers)
            }
            entry["table3"] = {name: float(a["strain_energy"][0, s]) for s, name in enumerate(slippers)}
        out["cases"].append(entry)
    return out


# ---------------------------------------------------------------- text


def _axis_of(cases: list[CaseData], preferred: str) -> str | None:
    names = sorted({k for c in cases for k in c.parameters})
    if preferred in names:
        return preferred
    return names[0] if names else None


def thesis_tables(cases: list[CaseData], slippers: list[str], dof_names: list[str], units: str) -> str:
    """Tables 2a/2b and 3a/3b as the thesis printed them (one realization per case)."""
    u = unit_system(units)
    acc_unit = f"{u.length}/{u.time}^2/1e5"
    energy_unit = f"{u.length}-{u.force}"
    k_axis = _axis_of(cases, "k")
    groups: dict[str, list[CaseData]] = {}
    for c in cases:
        groups.setdefault(label(c.parameters.get("profile", "")), []).append(c)
    order = _slipper_order(slippers)
    lines = []
    for profile, members in groups.items():
        letter = PROFILE_TABLE_LETTER.get(profile, "")
        title = {"a": "ORIGINAL SLEDYNE PROFILE", "b": "MONTE CARLO PROFILE"}.get(letter, f"{profile} profile".upper())
        lines += [f"TABLE 2{letter}. RESULTS OF {title}", f"MAXIMUM ACCELERATIONS IN {acc_unit.upper()}", ""]
        header = f"{'kA = kF':>10}  {'PEAK TIME':>9}  {'SLIPPER':<7}" + "".join(f"{d + 'dd':>9}" for d in dof_names)
        lines.append(header)
        for c in members:
            if not c.arrays:
                continue
            a = c.arrays
            k = label(c.parameters.get(k_axis)) if k_axis else ""
            for n, s in enumerate(order):
                acc = a["peak_accelerations"][0, s] / ACCELERATION_SCALE
                lines.append(
                    f"{k if n == 0 else '':>10}  {a['peak_time'][0, s]:>9.3f}  {slippers[s]:<7}"
                    + "".join(f"{v:>9.4f}" for v in acc)
                )
            lines.append("")
        lines += [
            f"TABLE 3{letter}. RESULTS OF {title}",
            f"TOTAL STRAIN ENERGY OF THE SLED IN {energy_unit.upper()}",
            "",
        ]
        lines.append(f"{'kA = kF':>10}" + "".join(f"{'PEAK AT ' + slippers[s]:>16}" for s in order))
        for c in members:
            if c.arrays:
                k = label(c.parameters.get(k_axis)) if k_axis else ""
                lines.append(f"{k:>10}" + "".join(f"{c.arrays['strain_energy'][0, s]:>16.3f}" for s in order))
        lines.append("")
    return "\n".join(lines)


def distribution_tables(cases: list[CaseData], slippers: list[str], dof_names: list[str], units: str) -> str:
    """Per case and slipper: the distribution of the peak force and of the strain energy."""
    u = unit_system(units)
    order = _slipper_order(slippers)
    lines = []
    quantities = [("strain_energy", f"{u.length}-{u.force}"), ("peak_force", u.force)]
    if all("peak_lateral_force" in c.arrays for c in cases if c.arrays):  # the 3-D ride: each direction too
        quantities += [("peak_vertical_force", u.force), ("peak_lateral_force", u.force)]
    for quantity, unit in quantities:
        title = (
            "PEAK RESULTANT FORCE"
            if quantity == "peak_force" and len(quantities) > 2
            else quantity.replace("_", " ").upper()
        )
        lines.append(f"{title} ({unit}): distribution over the realizations")
        lines.append(
            f"{'case':<28} {'slipper':<7} {'n':>6} {'mean':>11} {'std':>10} {'p50':>11} {'p90':>11} {'p99':>11} "
            f"{'max':>11} {'x100 Gumbel':>12} {'SE mean':>9} {'SE p99':>9}"
        )
        for c in cases:
            if not c.arrays:
                continue
            name = ", ".join(f"{k}={label(v)}" for k, v in c.parameters.items()) or f"case {c.index}"
            for s in order:
                if isinstance(c.arrays, CaseSummary):
                    st = c.arrays.statistics[f"{slippers[s]}.{quantity}"]
                else:
                    st = ensemble_statistics(c.arrays[quantity][:, s])
                rl = st.gumbel.return_level(100) if st.gumbel else math.nan
                lines.append(
                    f"{name[:28]:<28} {slippers[s]:<7} {st.n:>6} {st.mean:>11.4g} {st.std:>10.3g} {st.p50:>11.4g} "
                    f"{st.p90:>11.4g} {st.p99:>11.4g} {st.max:>11.4g} {rl:>12.4g} {st.se_mean:>9.3g} {st.se_p99:>9.3g}"
                )
        lines.append("")
    return "\n".join(lines)


def summary_tables(cases: list[CaseData], slippers: list[str], dof_names: list[str], units: str, layout: str) -> str:
    single = all(realizations_of(c) <= 1 for c in cases)
    if layout == "thesis" and single:
        return thesis_tables(cases, slippers, dof_names, units)
    return distribution_tables(cases, slippers, dof_names, units)
