"""The modal model handed to the ride (SGAMT's role in 1980; docs/design.md §4).

Produced by ``solver.fe.modal_model.build_modal_model`` from a structural model, or
read directly as JSON from another tool. It holds exactly what eqs. (4)-(15) need:

- the N mass points: their downtrack stations x_i and vertical lumped masses m_i;
- the k retained elastic modes of the sled restrained against translation at the slipper
  support points: ω_j, the generalized masses M_jj = φ_jᵀ M φ_j over *all* DOFs of the
  FE model, and the vertical components φ_ij at the mass points;
- the slipper stations (where the elastic modes are pinned).

Normalization: unit maximum vertical component by default (the thesis's accelerations in
in/s² follow from it); modes without vertical participation (in-plane) stay in the set
and respond with q̈ = 0 because every φ_ij of theirs is ~0.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from solver.units import UnitSystemName

SlipperName = Literal["F1", "F2", "A1", "A2"]


class ModalSlipper(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: SlipperName
    x: float = Field(description="downtrack station of the slipper support point")
    y: float = Field(0.0, description="lateral position (y left); F1/A1 ride the right rail (y < 0)")
    grid: int | None = Field(None, description="FE grid of the support point, when built from a model")


class ModalModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    units: UnitSystemName = "in-lbf-s"
    stations: list[float] = Field(description="x_i of the N mass points")
    masses: list[Annotated[float, Field(gt=0)]] = Field(description="vertical lumped mass m_i of each mass point")
    grids: list[int] | None = Field(None, description="FE grid id of each mass point, when built from a model")
    lateral: list[float] | None = Field(None, description="y_i of each mass point (for plots)")
    frequencies_hz: list[Annotated[float, Field(gt=0)]] = Field(description="ω_j / 2π of the k retained modes")
    generalized_mass: list[Annotated[float, Field(gt=0)]] = Field(description="M_jj = φ_jᵀ M φ_j over all DOFs")
    phi: list[list[float]] = Field(description="φ_ij: N rows (mass points) × k columns (modes), vertical components")
    slippers: list[ModalSlipper]
    normalization: Literal["max_vertical", "max", "mass"] = "max_vertical"
    mode_kinds: list[str] | None = Field(None, description='e.g. "vertical bending", "in-plane"')
    vertical_participation: list[float] | None = Field(
        None, description="fraction of each mode's kinetic energy in vertical motion of the mass points"
    )
    source: str | None = Field(None, description="what it was built from (file, content hash)")

    @model_validator(mode="after")
    def _shapes(self):
        n, k = len(self.stations), len(self.frequencies_hz)
        if len(self.masses) != n:
            raise ValueError(f"masses has {len(self.masses)} entries but stations has {n}")
        if len(self.phi) != n or any(len(row) != k for row in self.phi):
            raise ValueError(f"phi must be {n} rows (mass points) × {k} columns (modes)")
        if len(self.generalized_mass) != k:
            raise ValueError(f"generalized_mass has {len(self.generalized_mass)} entries but there are {k} modes")
        for name in ("grids", "lateral", "mode_kinds", "vertical_participation"):
            v = getattr(self, name)
            expected = n if name in ("grids", "lateral") else k
            if v is not None and len(v) != expected:
                raise ValueError(f"{name} has {len(v)} entries, expected {expected}")
        names = [s.name for s in self.slippers]
        if sorted(names) != sorted(set(names)):
            raise ValueError(f"slipper names must be unique, got {names}")
        return self

    # ---- array views used by the ride

    @property
    def x(self) -> np.ndarray:
        return np.asarray(self.stations, dtype=float)

    @property
    def m(self) -> np.ndarray:
        return np.asarray(self.masses, dtype=float)

    @property
    def phi_matrix(self) -> np.ndarray:
        return np.asarray(self.phi, dtype=float).reshape(len(self.stations), len(self.frequencies_hz))

    @property
    def omega(self) -> np.ndarray:
        return 2.0 * np.pi * np.asarray(self.frequencies_hz, dtype=float)

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_hz)
