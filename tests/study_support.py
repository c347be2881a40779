"""A small, fast study around the bundled sled for the study tests (not tests themselves)."""

from __future__ import annotations

from pathlib import Path

import yaml

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def small_study(realizations: int = 4, chunk: int = 2, seeds: str = "common", duration: float = 0.05) -> dict:
    base = yaml.safe_load((EXAMPLES / "thesis_study.yaml").read_text())["base"]
    base["model"] = str(EXAMPLES / "mx_forebody_a.bdf")
    base["duration"] = duration
    return {
        "name": "small",
        "base": base,
        "grid": [{"name": "k", "path": "slippers.stiffness", "values": [4.8e5, 1.92e6]}],
        "realizations": realizations,
        "chunk": chunk,
        "seed": 7,
        "seeds": seeds,
    }
