"""A study case's payload environments: PSD, SRS and g rms at chosen grids, with their levels.

``GET /studies/{id}/cases/{case}/environment?grids=61,11&directions=z`` re-rides the case's
realizations at every step (on first request; archived afterwards, ``api.environments``) and
answers per channel the P50, P95/50 and maximum of the PSD, the SRS (maximax) and the 1/3-octave
g rms over them, with the settings used; ``format=csv`` gives one channel's levels as a table.
"""

from __future__ import annotations

import io
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, Depends, Query, Request

from api import environments
from api.deps import ArchiveDep, Reader, ResourceId, SettingsDep
from api.negotiation import choose, immutable, json_bytes
from api.problems import invalid_field
from api.routes.results import CaseIndex, _content
from api.visibility import study_in_path_visible

# Every result of a study is the study's to show: 404 for a study the caller may not see (api.visibility).
router = APIRouter(prefix="/studies/{study_id}", tags=["results"], dependencies=[Depends(study_in_path_visible)])


@router.get("/cases/{case}/environment", responses=_content("json", "csv"))
def get_environment(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    study_id: ResourceId,
    case: CaseIndex,
    grids: Annotated[str, Query(max_length=400, description="comma-separated grid ids (planar ride: mass points)")],
    directions: Annotated[str, Query(max_length=20, description="comma-separated basic directions x, y, z")] = "z",
    realizations: Annotated[int | None, Query(ge=1, description="the first N realizations (default: all)")] = None,
    q: Annotated[float, Query(gt=0.5, le=1000, description="SRS amplification Q = 1/(2ζ)")] = 10.0,
    octave: Annotated[int, Query(ge=1, le=48, description="SRS natural frequencies per octave")] = 12,
    fmin: Annotated[float, Query(gt=0, le=1e6, description="lowest SRS natural frequency and band, Hz")] = 20.0,
    fmax: Annotated[float | None, Query(gt=0, le=1e6, description="highest, Hz (default f_s/10)")] = None,
    resolution: Annotated[float, Query(gt=0, le=1e5, description="PSD bin spacing Δf, Hz")] = 5.0,
    overlap: Annotated[float, Query(ge=0, lt=1, description="PSD segment overlap")] = 0.5,
    window: Annotated[str, Query(max_length=40, description="PSD window (scipy.signal.get_window)")] = "hann",
    channel: Annotated[str | None, Query(max_length=40, description="csv: the channel, e.g. 61.z")] = None,
    format: Annotated[Literal["json", "csv"] | None, Query()] = None,
):
    """Payload environments of one case at chosen grids: per channel the P50, P95/50 (normal
    tolerance limit on the log of the levels) and maximum of the PSD [g²/Hz], the absolute-
    acceleration SRS [g] and the 1/3-octave g rms over the realizations, each realization's
    overall g rms and peak |a|, and the Welch and SRS settings used (docs/environments.md)."""
    from solver.ride.environments import environment_summary

    fmt = choose(request, ("json", "csv"), format)
    chosen = environments.parse_channels(grids, directions)
    how = environments.parse_settings(q, octave, fmin, fmax, resolution, overlap, window)
    artifact = environments.environment(archive, study_id, case, chosen, how, realizations,
                                        settings.max_environment_rides)  # fmt: skip
    env = environments.read(archive, artifact)
    names = [c.name for c in env.channels]
    if fmt == "csv" and (channel or names[0]) not in names:
        raise invalid_field("channel", f"{channel!r} is not one of {names}")
    tag = f"{artifact.content_hash}-{fmt}-{channel}"

    def render():
        if fmt == "csv":
            return _levels_csv(env, channel or names[0])
        return json_bytes({"study": study_id, "case": case} | environment_summary(env))

    return immutable(request, tag, fmt, render)


def _levels_csv(env, name: str) -> bytes:
    """f, and the SRS's and PSD's P50 / P95-50 / max (one realization: its spectra), one table each."""
    out = io.StringIO()
    for quantity, unit in (("srs", "g"), ("psd", "g^2/Hz")):
        if len(env.realizations) > 1:
            lv = env.levels(quantity)[name]
            table = np.column_stack([lv.frequency, lv.p50, lv.p95_50, lv.maximum])
            header = f"f [Hz],{quantity}_p50 [{unit}],{quantity}_p95_50 [{unit}],{quantity}_max [{unit}]"
        else:
            c = [ch.name for ch in env.channels].index(name)
            s = env.spectra
            freq, values = (
                (s.srs_frequency, s.srs_maximax[0, c]) if quantity == "srs" else (s.psd_frequency, s.psd[0, c])
            )
            table, header = np.column_stack([freq, values]), f"f [Hz],{quantity} [{unit}]"
        out.write(header + "\n")
        np.savetxt(out, table, delimiter=",", fmt="%.17g")
    return out.getvalue().encode()
