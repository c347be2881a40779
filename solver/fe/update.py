"""Model updating: factors on card fields fitted so the model's modes match measured (target) modes.

Targets (``UpdateSpec``): modes, each a frequency and optionally a shape (components at named grids,
basic system) or the model mode it is (``mode``, 1-based); parameters (``solver.fe.sensitivity``) with
bounds on their factors. Pairing, redone at every evaluation of the residuals:

1. a target with ``mode`` is that mode of the model (modes in ascending frequency, rigid ones excluded);
2. targets with a shape take, among the modes left, the one-to-one assignment of largest total MAC;
3. the rest take, among the modes left, the one-to-one assignment of least total |f − f_t| / f_t.

Residuals: w_f (f − f_t)/f_t per target, and w_mac (1 − MAC) where a shape is given; minimized by
``scipy.optimize.least_squares`` (``trf``, bounds on the factors, start at 1) with the analytic
Jacobian: df/dx = (dλ/dx) / (8π² f), dMAC/dx from the shape sensitivities (Nelson).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import least_squares, linear_sum_assignment

from solver.fe.errors import ModelError
from solver.fe.modal import ModalResult, solve_modes
from solver.fe.model import StructuralModel
from solver.fe.participation import mode_kinds
from solver.fe.sensitivity import (
    Parameter,
    apply_factors,
    check_parameters,
    eigenvalue_sensitivities,
    mac,
    mac_gradient,
    matrix_derivatives,
    parameter_value,
    shape_sensitivities,
)

_COMPONENTS = {"T1": 0, "T2": 1, "T3": 2, "R1": 3, "R2": 4, "R3": 5}
ON_BOUND = 1e-6  # a factor within this relative distance of a bound is reported as on it


class TargetMode(BaseModel):
    model_config = ConfigDict(extra="forbid")
    frequency_hz: Annotated[float, Field(gt=0)]
    mode: Annotated[int, Field(ge=1)] | None = Field(None, description="the model mode it is (1-based)")
    shape: dict[int, dict[str, float]] | None = Field(
        None, description="grid → {component (1-6 or T1…R3): value}, basic components"
    )
    weight: Annotated[float, Field(ge=0)] = 1.0
    mac_weight: Annotated[float, Field(ge=0)] = 1.0


class ParameterSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    card: str
    id: Annotated[int, Field(ge=1)]
    field: str
    bounds: tuple[float, float] = (0.1, 10.0)


class UpdateSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    modes: Annotated[list[TargetMode], Field(min_length=1)]
    parameters: Annotated[list[ParameterSpec], Field(min_length=1)]
    n_modes: Annotated[int, Field(ge=1)] | None = Field(None, description="model modes computed for pairing")
    max_iterations: Annotated[int, Field(ge=1)] = 100


@dataclass
class UpdateResult:
    parameters: list[dict]
    modes: list[dict]
    converged: bool
    iterations: int
    cost_initial: float
    cost_final: float
    notes: list[str]
    model: StructuralModel
    initial: ModalResult
    final: ModalResult
    factors: np.ndarray
    final_modes: list[dict] = field(default_factory=list)

    def as_json(self) -> dict:
        keys = ("parameters", "modes", "converged", "iterations", "cost_initial", "cost_final", "notes")
        return {k: getattr(self, k) for k in keys} | {"final_modes": self.final_modes}


def _shape_index(model: StructuralModel, spec: UpdateSpec) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """Per target: (DOF indices in the basic shape vector, target values), or None."""
    out = []
    for t, target in enumerate(spec.modes):
        if not target.shape:
            out.append(None)
            continue
        dofs, vals = [], []
        for grid, comps in target.shape.items():
            if grid not in model.grid_index:
                raise ModelError(f"modes.{t}.shape: grid {grid} is not in the model")
            for comp, value in comps.items():
                c = _COMPONENTS.get(str(comp).upper(), int(comp) - 1 if str(comp) in "123456" else None)
                if c is None or not 0 <= c < 6:
                    raise ModelError(f"modes.{t}.shape.{grid}: component {comp!r} is not 1-6 or T1…R3")
                dofs.append(6 * model.grid_index[grid] + c)
                vals.append(value)
        v = np.array(vals, dtype=float)
        if not np.any(v):
            raise ModelError(f"modes.{t}.shape: every component is zero")
        out.append((np.array(dofs), v))
    return out


def pair_modes(result: ModalResult, spec: UpdateSpec, shapes) -> list[int]:
    """The model mode (0-based index into ``result``) of each target, by the module's rule."""
    elastic = [j for j in range(result.n_modes) if not result.rigid[j]]
    pairs: dict[int, int] = {}
    for t, target in enumerate(spec.modes):
        if target.mode is not None:
            if target.mode > len(elastic):
                raise ModelError(f"modes.{t}.mode: the model has {len(elastic)} elastic modes computed")
            pairs[t] = elastic[target.mode - 1]
    free = [j for j in elastic if j not in pairs.values()]
    for group, score in (
        ([t for t in range(len(spec.modes)) if t not in pairs and shapes[t] is not None], "mac"),
        ([t for t in range(len(spec.modes)) if t not in pairs and shapes[t] is None], "freq"),
    ):
        if not group:
            continue
        if len(group) > len(free):
            raise ModelError(f"{len(spec.modes)} targets but only {len(elastic)} elastic model modes to pair")
        cost = np.empty((len(group), len(free)))
        for a, t in enumerate(group):
            for b, j in enumerate(free):
                if score == "mac":
                    dofs, v = shapes[t]
                    cost[a, b] = -mac(v, result.shapes[dofs, j])
                else:
                    cost[a, b] = abs(result.frequencies_hz[j] / spec.modes[t].frequency_hz - 1.0)
        rows, cols = linear_sum_assignment(cost)
        taken = []
        for a, b in zip(rows, cols, strict=True):
            pairs[group[a]] = free[b]
            taken.append(free[b])
        free = [j for j in free if j not in taken]
    return [pairs[t] for t in range(len(spec.modes))]


class _Problem:
    def __init__(self, model: StructuralModel, spec: UpdateSpec):
        self.model, self.spec = model, spec
        self.params = [Parameter(p.card.upper(), p.id, p.field.upper(), tuple(p.bounds)) for p in spec.parameters]
        check_parameters(model, self.params)
        self.shapes = _shape_index(model, spec)
        wanted = max([t.mode or 0 for t in spec.modes] + [len(spec.modes)])
        self.n_modes = spec.n_modes or wanted + 6
        self.targets = np.array([t.frequency_hz for t in spec.modes])
        self._cache: dict[bytes, tuple] = {}

    def solve(self, x: np.ndarray):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            result = solve_modes(apply_factors(self.model, self.params, x), self.n_modes, normalization="mass")
            self._cache[key] = (result, pair_modes(result, self.spec, self.shapes))
        return self._cache[key]

    def residuals(self, x) -> np.ndarray:
        result, pairs = self.solve(x)
        r = []
        for t, target in enumerate(self.spec.modes):
            r.append(target.weight * (result.frequencies_hz[pairs[t]] / target.frequency_hz - 1.0))
            if self.shapes[t] is not None:
                dofs, v = self.shapes[t]
                r.append(target.mac_weight * (1.0 - mac(v, result.shapes[dofs, pairs[t]])))
        return np.array(r)

    def jacobian(self, x) -> np.ndarray:
        result, pairs = self.solve(x)
        derivs = matrix_derivatives(self.model, self.params, x)
        dlam = eigenvalue_sensitivities(result, derivs, pairs)
        with_shape = [t for t in range(len(pairs)) if self.shapes[t] is not None]
        dphi = shape_sensitivities(result, derivs, [pairs[t] for t in with_shape]) if with_shape else None
        rows = []
        for t, target in enumerate(self.spec.modes):
            f = result.frequencies_hz[pairs[t]]
            rows.append(target.weight * dlam[t] / (8.0 * np.pi**2 * f * target.frequency_hz))
            if self.shapes[t] is not None:
                dofs, v = self.shapes[t]
                k = with_shape.index(t)
                grad = mac_gradient(v, result.shapes[dofs, pairs[t]], dphi[dofs, k, :])
                rows.append(-target.mac_weight * grad)
        return np.vstack(rows)


def _reporting(residuals, spec: UpdateSpec, progress: Callable[[dict], None]):
    """``residuals`` that also report each evaluation (the count is scipy's ``nfev``)."""
    count = 0

    def reported(x):
        nonlocal count
        r = residuals(x)
        count += 1
        progress({"evaluations": count, "max_evaluations": spec.max_iterations, "cost": float(0.5 * r @ r)})
        return r

    return reported


def _macs(problem: _Problem, result: ModalResult, pairs) -> list[float | None]:
    out = []
    for t in range(len(pairs)):
        s = problem.shapes[t]
        out.append(None if s is None else mac(s[1], result.shapes[s[0], pairs[t]]))
    return out


def check_targets(model: StructuralModel, spec: UpdateSpec) -> None:
    """What ``update_model`` checks before it solves anything: each parameter names a card field the
    model has, with bounds that hold the start; each target shape names grids the model has and
    components 1-6 or T1…R3; a target's ``mode`` is within the modes computed. ``ModelError`` naming
    the parameter or the target (``modes.N…``) otherwise."""
    problem = _Problem(model, spec)
    for t, target in enumerate(spec.modes):
        if target.mode is not None and target.mode > problem.n_modes:
            raise ModelError(f"modes.{t}.mode: mode {target.mode} is beyond the {problem.n_modes} modes computed")


def update_model(
    model: StructuralModel, spec: UpdateSpec, *, progress: Callable[[dict], None] | None = None
) -> UpdateResult:
    """Fit the parameters' factors to the target modes (see the module docstring). ``progress``, if
    given, is called after every residual evaluation with ``{evaluations, max_evaluations, cost}``
    (an exception it raises stops the fit: a service's cancel)."""
    problem = _Problem(model, spec)
    residuals = problem.residuals if progress is None else _reporting(problem.residuals, spec, progress)
    params = problem.params
    x0 = np.ones(len(params))
    lo = np.array([p.bounds[0] for p in params])
    hi = np.array([p.bounds[1] for p in params])
    r0 = problem.residuals(x0)
    initial, pairs0 = problem.solve(x0)
    fit = least_squares(
        residuals,
        x0,
        jac=problem.jacobian,
        bounds=(lo, hi),
        method="trf",
        ftol=1e-10,
        xtol=1e-10,
        gtol=1e-10,
        max_nfev=spec.max_iterations,
    )
    x = fit.x
    final, pairs = problem.solve(x)
    updated = apply_factors(model, params, x)
    notes = []
    out_params = []
    for i, p in enumerate(params):
        v0 = parameter_value(model, p)
        out_params.append(
            {
                "card": p.card,
                "id": p.id,
                "field": p.field,
                "initial": v0,
                "estimate": float(v0 * x[i]),
                "factor": float(x[i]),
            }
        )
        for side, b in (("lower", lo[i]), ("upper", hi[i])):
            if abs(x[i] - b) <= ON_BOUND * b:
                want = "less" if side == "lower" else "more"
                notes.append(
                    f"{p.label}: factor {x[i]:.6g} is on its {side} bound {b:g} — the targets ask for {want} "
                    "than the bounds allow"
                )
    mac0, mac1 = _macs(problem, initial, pairs0), _macs(problem, final, pairs)
    modes = [
        {
            "target_hz": t.frequency_hz,
            "initial_hz": float(initial.frequencies_hz[pairs0[k]]),
            "final_hz": float(final.frequencies_hz[pairs[k]]),
            "mac_initial": mac0[k],
            "mac_final": mac1[k],
            "mode": pairs[k] + 1,
        }
        for k, t in enumerate(spec.modes)
    ]
    if pairs != pairs0:
        notes.append(
            f"pairing changed during the update: model modes {[j + 1 for j in pairs0]} → {[j + 1 for j in pairs]}"
        )
    if not fit.success:
        notes.append(f"not converged: {fit.message}")
    kinds = mode_kinds(final)
    final_modes = [
        {"mode": j + 1, "frequency_hz": float(final.frequencies_hz[j]), "kind": kinds[j]} for j in range(final.n_modes)
    ]
    return UpdateResult(
        parameters=out_params,
        modes=modes,
        converged=bool(fit.success),
        iterations=int(fit.nfev),
        cost_initial=float(0.5 * r0 @ r0),
        cost_final=float(fit.cost),
        notes=notes,
        model=updated,
        initial=initial,
        final=final,
        factors=x,
        final_modes=final_modes,
    )
