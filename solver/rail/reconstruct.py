"""The RECONSTRUCTED 430-point Holloman rail-roughness set, and the script that made it.

The thesis (§IV) used 430 rail-height measurements over 400 ft of the Holloman track in ten
segments, but prints only their histogram (Table 1); the measurements are not public. This module
builds a deterministic stand-in that keeps exactly what the thesis states (the histogram, the ten
segment lengths each starting at 0, the normalization with one value at -1) and orders the values
along the rail by an assumed Gaussian AR(1) correlation; the method is in docs/rail-roughness.md §3.
Run ``python -m solver.rail.reconstruct`` to rewrite ``solver/data/holloman_reconstructed.json``,
``--check`` to verify the shipped file is what this script makes.

It is a RECONSTRUCTION. Every profile built from it says so in its notes.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.special import ndtri

from solver.rail.table1 import Histogram, segment_lengths, table1

RECONSTRUCTION_SEED = 1980  # SeedSequence entropy; the thesis's year, nothing more
AR1_RHO = 0.9  # neighbour correlation of the ordering series (assumed, see module docstring)
DECIMALS = 6  # values are stored rounded; every value is ≥ 1e-3 from an interval edge
DATA_FILE = "data/holloman_reconstructed.json"

LABEL = "RECONSTRUCTION - not the Holloman measurements"
NOTE = (
    "built from the RECONSTRUCTED Holloman set (solver/data/holloman_reconstructed.json): "
    "Table 1's counts and the thesis's segments exactly, the order along the rail synthetic"
)


def target_values(hist: Histogram, n_starts: int) -> tuple[np.ndarray, np.ndarray]:
    """The 430 values: (segment-start zeros, the other values sorted ascending)."""
    zero_bin = int(hist.interval_index(0.0))
    rest = []
    for j, (lo, hi, n) in enumerate(zip(hist.low, hist.high, hist.freq, strict=True)):
        n = int(n) - (n_starts if j == zero_bin else 0)
        if n < 0:
            raise ValueError("more segments than values in the interval holding 0")
        k = np.arange(n)
        # The extreme (first) interval includes its low edge, so that min = -1 = -V_max exactly.
        offset = k if j == 0 else k + 0.5
        rest.append(lo + offset * (hi - lo) / max(n, 1))
    return np.zeros(n_starts), np.sort(np.concatenate(rest))


def _normals(seed: int, n: int) -> np.ndarray:
    raw = np.random.PCG64(np.random.SeedSequence(seed)).random_raw(n)
    u = ((raw >> np.uint64(11)).astype(np.float64) + 0.5) * 2.0**-53  # open interval (0, 1)
    return ndtri(u)


def reconstruct(seed: int = RECONSTRUCTION_SEED, rho: float = AR1_RHO) -> list[np.ndarray]:
    """The ten reconstructed segments (normalized values), deterministic in (seed, rho)."""
    hist = table1()
    lengths = segment_lengths()
    zeros, rest = target_values(hist, len(lengths))
    # Start each segment's series at the quantile the value 0 has in the target set.
    all_values = np.concatenate([zeros, rest])
    q0 = ((all_values < 0).sum() + 0.5 * (all_values == 0).sum()) / all_values.size
    z0 = float(ndtri(q0))
    e = _normals(seed, int(sum(lengths)) - len(lengths))
    series, k = [], 0
    for n in lengths:
        z = np.empty(n)
        z[0] = z0
        for i in range(1, n):
            z[i] = rho * z[i - 1] + np.sqrt(1.0 - rho * rho) * e[k]
            k += 1
        series.append(z)
    inner = np.concatenate([z[1:] for z in series])
    ranks = np.empty(inner.size, dtype=np.int64)
    ranks[np.argsort(inner, kind="stable")] = np.arange(inner.size)
    mapped = np.round(rest[ranks], DECIMALS)
    segments, k = [], 0
    for n in lengths:
        segments.append(np.concatenate([[0.0], mapped[k : k + n - 1]]))
        k += n - 1
    return segments


def lag1_autocorrelation(segments: list[np.ndarray]) -> float:
    """Pooled lag-1 correlation of neighbouring values within segments."""
    a = np.concatenate([s[:-1] for s in segments])
    b = np.concatenate([s[1:] for s in segments])
    return float(np.corrcoef(a, b)[0, 1])


def document(seed: int = RECONSTRUCTION_SEED, rho: float = AR1_RHO) -> dict:
    segments = reconstruct(seed, rho)
    values = np.concatenate(segments)
    return {
        "RECONSTRUCTION": LABEL,
        "title": "Reconstructed 430-point Holloman rail-roughness set (RECONSTRUCTION)",
        "warning": (
            "These are NOT the Holloman measurements, which the thesis does not print. They are a "
            "synthetic set with exactly the published properties (Table 1 counts, the ten segments "
            "starting at 0) and an assumed spatial correlation. Label every result that uses them."
        ),
        "units": "dimensionless: V_i / V_max (multiply by V_max, in model length units)",
        "constraints_source": "Tischler 1980, AFIT/GAE/AA/80D-22, Section IV and Table 1",
        "method": {
            "summary": (
                "Values spread evenly inside each Table 1 interval (low + (k+1/2) width / FREQ_j; "
                "the extreme interval low + k width / FREQ_j, giving -1 exactly), ten exact zeros "
                "as segment starts, ordered along the rail by rank-mapping onto a Gaussian AR(1) "
                "series per segment started at the Gaussian quantile of 0."
            ),
            "ar1_rho": rho,
            "ar1_rho_note": "assumed: neighbour correlation 0.9 at ~0.93 ft spacing, correlation length ~9 ft",
            "seed": {"entropy": seed, "spawn_key": []},
            "uniforms": "raw PCG64 stream of SeedSequence(entropy), (raw >> 11 + 0.5) * 2**-53, normals by scipy.special.ndtri",
            "rounded_to_decimals": DECIMALS,
            "generator": "python -m solver.rail.reconstruct (solver/rail/reconstruct.py)",
        },
        "segment_lengths": [len(s) for s in segments],
        "checks": {
            "count": int(values.size),
            "counts_per_interval": table1().counts(values).tolist(),
            "min": float(values.min()),
            "max": float(values.max()),
            "mean": float(values.mean()),
            "std": float(values.std()),
            "lag1_autocorrelation_within_segments": round(lag1_autocorrelation(segments), 4),
        },
        "segments": [s.tolist() for s in segments],
    }


def render(doc: dict) -> str:
    """The file's text: metadata indented, each segment on one line (diff-friendly)."""
    head = {k: v for k, v in doc.items() if k != "segments"}
    text = json.dumps(head, indent=2)[:-2]
    rows = ",\n".join("    " + json.dumps(s) for s in doc["segments"])
    return f'{text},\n  "segments": [\n{rows}\n  ]\n}}\n'


@dataclass(frozen=True)
class MeasurementSet:
    """A normalized measurement set split into segments (each a 1-D array, V_i / V_max)."""

    segments: tuple[np.ndarray, ...]
    label: str
    notes: tuple[str, ...] = ()

    @property
    def lengths(self) -> tuple[int, ...]:
        return tuple(len(s) for s in self.segments)

    @property
    def values(self) -> np.ndarray:
        return np.concatenate(self.segments)


@lru_cache(maxsize=1)
def load_reconstructed() -> MeasurementSet:
    """The shipped reconstructed set (``solver/data/holloman_reconstructed.json``)."""
    text = resources.files("solver").joinpath(DATA_FILE).read_text(encoding="utf-8")
    doc = json.loads(text)
    if "RECONSTRUCTION" not in doc:
        raise ValueError(f"{DATA_FILE} is not labelled as a reconstruction")
    segments = tuple(np.asarray(s, dtype=float) for s in doc["segments"])
    for s in segments:
        s.setflags(write=False)
    return MeasurementSet(segments, doc["RECONSTRUCTION"], (NOTE,))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write (or --check) the reconstructed Holloman set.")
    parser.add_argument("--check", action="store_true", help="verify the shipped file; write nothing")
    parser.add_argument("--out", type=Path, help="write here instead of the package data file")
    args = parser.parse_args(argv)
    text = render(document())
    target = args.out or Path(str(resources.files("solver").joinpath(DATA_FILE)))
    if args.check:
        same = target.exists() and target.read_text(encoding="utf-8") == text
        print(f"{target}: {'up to date' if same else 'DIFFERS from what the generator makes'}")
        return 0 if same else 1
    target.write_text(text, encoding="utf-8")
    print(f"wrote {target} ({LABEL})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
