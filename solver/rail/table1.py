"""Table 1 of the thesis: the histogram of the 430 Holloman rail-height measurements (§IV).

The thesis normalizes each measurement V_i by V_max (|V_i| ≤ |V_max|), bins the normalized
values into 18 left-closed intervals [low_j, high_j), assigns each interval the value VAL_j and
counts FREQ_j measurements in it (Σ FREQ_j = 430). PMF_j = FREQ_j / 430 and CDF_k = Σ_{j≤k} PMF_j
are the basis of the inverse-transform (Monte Carlo) profile. The data lives in
``solver/data/table1.json`` with its source; this module only loads and uses it.

V_max is not in the thesis. It is an input of the histogram profile kinds, in the model's length
unit. :data:`THESIS_VMAX_INCHES` is the value the thesis examples use, inferred from the thesis's
own tables (``sledyne calibrate examples/calibrate_thesis.yaml``; docs/calibration.md), with its
interval; :data:`ASSUMED_VMAX_INCHES` is what ``sledyne profile`` falls back on when none is given,
an explicit **assumption**.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from solver.units import UnitSystem, unit_system

#: Assumed V_max for the bundled examples, in inches: an ASSUMPTION, not thesis data. Chosen so
#: the normalized histogram (σ ≈ 0.36 V_max) gives σ ≈ 0.036 in (≈ 0.9 mm) and peaks of ±0.1 in,
#: the order of the thesis's 1/8-in slipper gap (half-gap 1/16 in) and of a surveyed rail's
#: millimetre-level alignment tolerance, so the slippers do cross the gap.
ASSUMED_VMAX_INCHES = 0.1

#: V_max of the thesis examples, in inches: the calibration of examples/calibrate_thesis.yaml (the
#: bundled reconstructed sled against Tables 2b and 3 at the three stiffnesses), its estimate and
#: 95 % Monte Carlo adjusted profile interval as docs/calibration.md reports them (a lower bound on
#: the uncertainty: the observations are not independent, and the estimate moved to 0.028 in with
#: fewer local points). The examples' YAML states the same value and
#: source (tests/test_rail_table1.py checks that they agree).
THESIS_VMAX_INCHES = 0.0243
THESIS_VMAX_INTERVAL_INCHES = (0.0221, 0.0266)
THESIS_VMAX_SOURCE = (
    "inferred from the thesis's own tables (Tables 2b and 3 at three stiffnesses, on the reconstructed "
    f"sled: examples/calibrate_thesis.yaml), 95 % interval [{THESIS_VMAX_INTERVAL_INCHES[0]:g}, "
    f"{THESIS_VMAX_INTERVAL_INCHES[1]:g}] in (Monte Carlo adjusted profile; docs/calibration.md)"
)

ASSUMED_VMAX_NOTE = (
    "V_max = 0.1 in is an ASSUMPTION (the thesis does not give V_max): it makes the normalized "
    "Table 1 histogram a roughness of sigma ~ 0.036 in, the order of the 1/8 in slipper gap"
)


@dataclass(frozen=True)
class Histogram:
    """A rail-roughness histogram: intervals [low_j, high_j), values VAL_j and counts FREQ_j."""

    low: np.ndarray
    high: np.ndarray
    val: np.ndarray
    freq: np.ndarray
    source: str = ""

    def __post_init__(self):
        for name in ("low", "high", "val"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        object.__setattr__(self, "freq", np.asarray(self.freq, dtype=np.int64))

    @property
    def total(self) -> int:
        return int(self.freq.sum())

    @property
    def pmf(self) -> np.ndarray:
        """PMF_j = FREQ_j / total, exactly (not the thesis's two-decimal column)."""
        return self.freq / self.total

    @property
    def cdf(self) -> np.ndarray:
        return np.cumsum(self.freq) / self.total

    @property
    def edges(self) -> np.ndarray:
        return np.append(self.low, self.high[-1])

    def interval_index(self, values) -> np.ndarray:
        """Index j of the interval [low_j, high_j) holding each (normalized) value; -1 outside."""
        v = np.asarray(values, dtype=float)
        j = np.searchsorted(self.edges, v, side="right") - 1
        return np.where((v >= self.low[0]) & (v < self.high[-1]), j, -1)

    def counts(self, values) -> np.ndarray:
        """Number of values in each interval (values outside every interval are not counted)."""
        j = self.interval_index(values).ravel()
        return np.bincount(j[j >= 0], minlength=len(self.freq))

    def mean(self) -> float:
        return float(self.pmf @ self.val)

    def std(self) -> float:
        return float(np.sqrt(self.pmf @ (self.val - self.mean()) ** 2))


@lru_cache(maxsize=1)
def table1_data() -> dict:
    """The raw ``table1.json`` document (source, printed columns, segment lengths)."""
    text = resources.files("solver").joinpath("data/table1.json").read_text(encoding="utf-8")
    return json.loads(text)


@lru_cache(maxsize=1)
def table1() -> Histogram:
    """Table 1 as a :class:`Histogram` (18 intervals, Σ FREQ = 430)."""
    d = table1_data()
    return Histogram(d["interval_low"], d["interval_high"], d["val"], d["freq"], d["source"])


def segment_lengths() -> tuple[int, ...]:
    """The ten segment lengths of §IV: 41, 61, 48, 40, 44, 36, 31, 21, 63, 45 (Σ = 430)."""
    return tuple(table1_data()["segment_lengths"])


def assumed_vmax(units: str | UnitSystem) -> float:
    """:data:`ASSUMED_VMAX_INCHES` in the model's length unit (explicit conversion via feet)."""
    u = unit_system(units) if isinstance(units, str) else units
    return ASSUMED_VMAX_INCHES / 12.0 * u.length_per_foot


def chi_square(counts, hist: Histogram | None = None) -> tuple[float, int, float]:
    """Pearson χ² of observed interval counts against ``hist``'s exact probabilities.

    Returns (statistic, degrees of freedom = intervals − 1, p-value). Every Table 1 interval
    has expected count ≥ 5 for samples of 1,000 draws or more, as the χ² approximation needs.
    """
    hist = hist or table1()
    counts = np.asarray(counts, dtype=float)
    expected = counts.sum() * hist.pmf
    stat = float(((counts - expected) ** 2 / expected).sum())
    dof = len(counts) - 1
    from scipy import stats  # imported here: scipy.stats costs half a second at CLI start-up

    return stat, dof, float(stats.chi2.sf(stat, dof))
