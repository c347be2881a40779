"""The ride's shared types: what the driver prepares and every integrator reads and returns.

Below both the driver and the integrators (as scipy's ``integrate/_ivp/base.py``): the driver
builds a ``RideProblem``, cuts its realizations into ``LaneBatch``es and hands them to an
integrator, which fills one ``LaneOutputs`` per batch; ``assemble`` stacks those into an
``EnsembleResult`` (and ``RideHistory``s) in realization order. Each integrator declares its
options as an ``IntegratorOptions`` model; the driver keeps the registry of integrators.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from solver.rail.profile import RailProfile
from solver.ride.buffers import private_zeros
from solver.ride.equations import RideSystem, Velocity
from solver.ride.errors import RideInputError
from solver.ride.kernel import (
    N_ABS,
    N_INDEX,
    N_SIGNED,
    N_SLOTS,
    N_TIME,
    O_CONTACT,
    O_IMPACTS,
    OBS_ROWS,
    P_ABS,
    P_DAMPER,
    P_SPRING,
    P_STATE,
    P_TIME,
    P_TOTAL,
    W_DAMPER,
    W_RAIL,
    W_SPRING,
    W_STATE,
    W_TOTAL,
    WS_ROWS,
)
from solver.ride.records import NodeBound, Observations, Observer, Samples, Sled, Timeline
from solver.ride.results import EnsembleResult, IntegrationReport, RideHistory, divergence_message


class IntegratorOptions(BaseModel):
    """What every integrator takes: its ``method`` name and the base step h = Δ / (steps_per_station · v_max)."""

    model_config = ConfigDict(extra="forbid")

    method: str
    steps_per_station: float = Field(10.0, gt=0, allow_inf_nan=False)


@dataclass(frozen=True)
class KernelInputs:
    """The compiled kernel's parameters, the same for every batch (``records``)."""

    sled: Sled
    timeline: Timeline
    nodes: np.ndarray  # the node matrix transposed, (k+2) × N
    node_bound: NodeBound

    def observer(self, bound: float) -> Observer:
        """The observer's record with scratch of its own (batches run in threads)."""
        inv_stiffness = self.sled.slippers.inv_stiffness
        return Observer(self.nodes, self.node_bound, bound, inv_stiffness, private_zeros(self.nodes.shape[1]))


@dataclass
class RideProblem:
    """Everything an integrator needs, prepared once by the driver.

    ``kernel_system`` is ``system`` without the modes that cannot move (``driver.vertical_modes``);
    ``keep`` maps its DOFs into η (−1: none), and ``y0`` is already reduced to them.
    """

    system: RideSystem
    kernel_system: RideSystem
    keep: np.ndarray
    inputs: KernelInputs
    profile: RailProfile
    velocity: Velocity
    t0: float
    duration: float
    h: float  # the base step (the largest step of the converged integrator)
    n_steps: int  # ⌈duration / h⌉
    y0: np.ndarray  # (R, 2n)
    bound: float  # divergence bound, length units
    history_every: int  # steps of h between history samples (0: none)


@dataclass
class LaneBatch:
    """VL lanes of realizations: ``index`` into the problem's realizations (−1 for padding)."""

    index: np.ndarray
    profile: np.ndarray | None  # (tracks, stations, VL); None once the batch is integrated
    y: np.ndarray  # (2n·VL,) lanes innermost
    n_dof: int

    @property
    def lanes(self) -> int:
        return len(self.index)

    @property
    def tag(self) -> tuple:
        """The compiled code's lane count, as a tuple's length (one variant per VL)."""
        return (0,) * self.lanes


@dataclass
class LaneOutputs:
    """What an integrator returns for one batch of VL lanes: the observer's arrays, the history
    buffers with the rows written, and the steps taken (the most of any lane) and contact changes
    located (all lanes; the converged integrator)."""

    observed: Observations
    samples: Samples
    rows: int = 0
    steps: int = 0
    events: int = 0

    @classmethod
    def zeros(cls, lanes: int, n_dof: int, n_samples: int) -> LaneOutputs:
        """Zeroed outputs; the observer's on cache lines of their own (written every step by one thread)."""
        observed = Observations(
            obs=private_zeros((OBS_ROWS + n_dof) * lanes),
            peak=private_zeros((N_SLOTS, 6, lanes)),
            peak_acc=private_zeros((N_SLOTS, n_dof, lanes)),
            node_max=private_zeros((4, lanes)),
            status=private_zeros(lanes, dtype=np.int64),
            div=private_zeros((4, lanes)),
        )
        samples = Samples(
            t=np.zeros((n_samples, 2)),
            y=np.zeros((n_samples, 3 * n_dof, lanes)),
            slippers=np.zeros((n_samples, N_SLOTS, WS_ROWS, lanes)),
        )
        return cls(observed, samples)


def assemble(problem: RideProblem, parts, report: IntegrationReport, seeds) -> tuple[EnsembleResult, list | None]:
    """Stack batch outputs [(LaneBatch, LaneOutputs)] into realization order, DOFs back into η."""
    system = problem.system
    R = problem.profile.n_realizations
    S, n = len(system.slippers), system.n_dof
    peak = np.zeros((R, S, 6))
    peak_acc = np.zeros((R, S, n))
    impacts = np.zeros((R, S), dtype=np.int64)
    contact = np.zeros((R, S))
    node_max = np.zeros((R, 4))
    status = np.zeros(R, dtype=np.int64)
    div = np.zeros((R, 4))
    histories = [None] * R if problem.history_every > 0 else None
    names = [s.name for s in system.slippers]
    keep = problem.keep
    real = keep >= 0
    for batch, out in parts:
        VL = batch.lanes
        seen = out.observed
        obs = seen.obs.reshape(-1, VL)
        for b, r in enumerate(batch.index):
            if r < 0:
                continue
            peak[r] = seen.peak[:S, :, b]
            peak_acc[r][:, keep[real]] = seen.peak_acc[:S, real, b]
            impacts[r] = obs[O_IMPACTS : O_IMPACTS + S, b].astype(np.int64)
            contact[r] = obs[O_CONTACT : O_CONTACT + S, b]
            node_max[r] = seen.node_max[:, b]
            status[r] = seen.status[b]
            div[r] = seen.div[:, b]
            if histories is not None:
                histories[r] = lane_history(out, b, n, S, keep)
    messages = [
        divergence_message(problem.kernel_system, names, div[r], problem.bound) if status[r] else None for r in range(R)
    ]

    def column(a, c):
        return np.ascontiguousarray(a[..., c])

    ens = EnsembleResult(
        system=system,
        slipper_names=names,
        peak_force=column(peak, P_ABS),
        force_at_peak=column(peak, P_TOTAL),
        spring_at_peak=column(peak, P_SPRING),
        damper_at_peak=column(peak, P_DAMPER),
        peak_time=column(peak, P_TIME),
        state_at_peak=column(peak, P_STATE).astype(np.int64),
        peak_acc=peak_acc,
        impacts=impacts,
        contact_fraction=contact / report.integrated_time,
        node_max_value=column(node_max, N_ABS),
        node_max_signed=column(node_max, N_SIGNED),
        node_max_index=column(node_max, N_INDEX).astype(np.int64),
        node_max_time=column(node_max, N_TIME),
        status=status,
        divergence=messages,
        divergence_time=div[:, 0].copy(),
        integration=report,
        duration=problem.duration,
        seeds=seeds,
    )
    return ens, histories


def lane_history(out: LaneOutputs, b: int, n: int, S: int, keep: np.ndarray) -> RideHistory:
    """Lane b's history from a batch's buffers, the kernel's DOFs put back into η (n of them)."""
    rows, m = out.rows, len(keep)
    real = keep >= 0
    hy, hs = out.samples.y[:rows, :, b], out.samples.slippers[:rows, :S, :, b]

    def full(block):
        x = np.zeros((rows, n))
        x[:, keep[real]] = block[:, real]
        return x

    return RideHistory(
        t=out.samples.t[:rows, 0].copy(),
        X=out.samples.t[:rows, 1].copy(),
        eta=full(hy[:, :m]),
        eta_dot=full(hy[:, m : 2 * m]),
        eta_ddot=full(hy[:, 2 * m :]),
        spring=hs[:, :, W_SPRING].copy(),
        damper=hs[:, :, W_DAMPER].copy(),
        total=hs[:, :, W_TOTAL].copy(),
        state=hs[:, :, W_STATE].astype(np.int8),
        rail=hs[:, :, W_RAIL].copy(),
    )


def initial_state(initial, R: int, n: int, static) -> np.ndarray:
    """(R, 2n) starting states: ``"static"`` (``static()`` gives η at rest on the rails, η̇ = 0),
    ``"rest"`` (η = 0) or explicit (η, η̇) values for every realization or each."""
    y0 = np.zeros((R, 2 * n))
    if isinstance(initial, str):
        if initial == "rest":
            return y0
        if initial != "static":
            raise RideInputError("initial", f"must be 'static', 'rest' or explicit values, got {initial!r}")
        y0[:, :n] = static()
        return y0
    given = np.asarray(initial, dtype=float)
    if given.shape[-1] != 2 * n:
        raise RideInputError("initial", f"an explicit initial state needs 2n = {2 * n} values, got {given.shape[-1]}")
    y0[:] = given
    return y0
