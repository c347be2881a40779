"""A study's results: summary tables, the per-realization table, and for any one realization its time
histories, inertial load cases and deformations.

Formats by ``?format=`` or ``Accept``. Everything here is immutable once made and is served with its
artifact's hash as ETag. Tables exist once the study's reduce step has run (409 before); histories,
load cases and deformations are made by re-riding the realization on first request (``api.replay``).
"""

from __future__ import annotations

import io
import json
from typing import Annotated, Literal, NamedTuple

import numpy as np
import pyarrow as pa
from fastapi import APIRouter, Depends, Path, Query, Request

from api import replay
from api.deps import ArchiveDep, Reader, ResourceId, SettingsDep
from api.negotiation import choose, immutable, json_bytes
from api.problems import Problem, conflict, invalid_field, responses
from api.routes.studies import RETRY_AFTER_S, get_record
from api.visibility import study_in_path_visible
from archive.reduce import RESULTS_TABLE, stored_tables
from archive.store import Archive
from solver.ride.decimate import envelope, every_for
from solver.study.statistics import SCALAR_STATISTICS

# Every result of a study is the study's to show: 404 for a study the caller may not see (api.visibility).
router = APIRouter(prefix="/studies/{study_id}", tags=["results"], dependencies=[Depends(study_in_path_visible)])

STAT_COLUMNS = SCALAR_STATISTICS  # every scalar a quantity has, in small and streamed studies alike
CaseIndex = Annotated[int, Path(ge=0, le=10_000_000)]
RealizationIndex = Annotated[int, Path(ge=0, le=10_000_000)]


def _content(*formats: str, extra: tuple[int, ...] = ()) -> dict:
    from api.negotiation import MEDIA_TYPES

    return {
        200: {"content": {MEDIA_TYPES[f].split(";")[0]: {} for f in formats}, "description": "the result"},
        304: {"description": "not modified"},
        **responses(401, 404, 406, 409, 422, *extra),
    }


def _not_ready(archive: Archive, study_id: int) -> Problem:
    study = get_record(archive, study_id)
    return conflict(
        "Results not ready",
        f"the study is {study.status.value}; its tables are made when every run is done",
        headers={"Retry-After": RETRY_AFTER_S},
    )


def _render_table(table: pa.Table, fmt: str) -> bytes:
    if fmt == "csv":
        import pyarrow.csv as pacsv

        sink = io.BytesIO()
        pacsv.write_csv(table, sink)
        return sink.getvalue()
    if fmt == "parquet":
        import pyarrow.parquet as pq

        sink = io.BytesIO()
        pq.write_table(table, sink, compression="zstd")
        return sink.getvalue()
    return json_bytes({"columns": table.column_names, "rows": table.to_pylist()})


def statistics_table(doc: dict) -> pa.Table:
    """The tables document's statistics flat: one row per (case, quantity)."""
    params = sorted({k for c in doc["cases"] for k in c.get("parameters", {})})
    rows = []
    for case in doc["cases"]:
        for quantity, st in (case.get("statistics") or {}).items():
            row = {"case": case["index"]}
            for p in params:
                v = case["parameters"].get(p)
                row[f"param.{p}"] = json.dumps(v, sort_keys=True) if isinstance(v, dict | list) else v
            row["quantity"] = quantity
            for name in STAT_COLUMNS:
                row[name] = st.get(name)
            gumbel = st.get("gumbel") or {}
            row["gumbel_location"], row["gumbel_scale"] = gumbel.get("location"), gumbel.get("scale")
            rows.append(row)
    return pa.Table.from_pylist(rows) if rows else pa.table({"case": pa.array([], pa.int64())})


@router.get("/tables", responses=_content("json", "text", "csv", "parquet"))
def get_tables(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    study_id: ResourceId,
    format: Annotated[Literal["json", "text", "csv", "parquet"] | None, Query()] = None,
):
    """Summary tables: per case the ensemble statistics of every peak quantity (and, for single rides,
    Tables 2 and 3). JSON is what ``sledyne study --json`` prints, text what ``sledyne study`` prints,
    CSV and Parquet the statistics one row per case and quantity."""
    get_record(archive, study_id)
    fmt = choose(request, ("json", "text", "csv", "parquet"), format)
    found = stored_tables(archive, study_id)
    if found is None:
        raise _not_ready(archive, study_id)
    doc, text, artifact = found
    render = {
        "json": lambda: json_bytes(doc),
        "text": lambda: text.encode(),
        "csv": lambda: _render_table(statistics_table(doc), "csv"),
        "parquet": lambda: _render_table(statistics_table(doc), "parquet"),
    }[fmt]
    return immutable(request, f"{artifact.content_hash}-{fmt}", fmt, render)


@router.get("/realizations", responses=_content("parquet", "csv", "json"))
def get_realizations(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    study_id: ResourceId,
    format: Annotated[Literal["parquet", "csv", "json"] | None, Query()] = None,
):
    """One row per (case, realization): the axis values, every slipper's peak force, its time, the
    accelerations there, the strain energy of its load case, impacts, contact fraction."""
    get_record(archive, study_id)
    fmt = choose(request, ("parquet", "csv", "json"), format)
    page = archive.list_artifacts(study_id=study_id, kind=RESULTS_TABLE, limit=1000)
    if not page.items:
        raise _not_ready(archive, study_id)
    artifact = max(page.items, key=lambda a: a.id)
    path = archive.artifact_path(artifact)
    if fmt == "parquet":
        return immutable(request, artifact.content_hash, fmt, path.read_bytes, filename=f"study-{study_id}.parquet")

    def render():
        import pyarrow.parquet as pq

        return _render_table(pq.read_table(path), fmt)

    return immutable(request, f"{artifact.content_hash}-{fmt}", fmt, render)


_REALIZATION = "/cases/{case}/realizations/{realization}"


class Realization(NamedTuple):
    study_id: int
    case: int
    realization: int


async def _realization(study_id: ResourceId, case: CaseIndex, realization: RealizationIndex) -> Realization:
    """The path's study, case and realization, validated (a coroutine: no thread hop)."""
    return Realization(study_id, case, realization)


At = Annotated[Realization, Depends(_realization)]


DECIMATION = (
    "min-max: row 0 is the initial state; after it, each bucket of `every` integration steps (times `stride` "
    "when max_points asks for fewer rows) is two rows holding, in every column, the bucket's minimum and "
    "maximum in the order they occurred. Every column's extremes are the ride's, bit for bit; a value's "
    "time is known to within its bucket. every=1 without max_points: every step."
)


@router.get(f"{_REALIZATION}/history", responses=_content("json", "csv"))
def get_history(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    at: At,
    every: Annotated[
        int | None,
        Query(
            ge=1,
            le=100_000,
            description="integration steps per min–max bucket: 1 = every step; N = each bucket of N steps as its "
            "minimum and maximum in every column (default: the spec's history.every)",
        ),
    ] = None,
    max_points: Annotated[
        int | None,
        Query(ge=3, le=10_000_000, description="at most this many samples (coarser min–max buckets, extremes kept)"),
    ] = None,
    columns: Annotated[
        str | None, Query(max_length=2000, description="comma-separated names, e.g. t,z_ddot,F1_force")
    ] = None,
    format: Annotated[Literal["json", "csv"] | None, Query()] = None,
):
    """Time histories of one realization (z, θ, q and their rates and accelerations; per slipper spring,
    damper and total force, contact state, rail height), re-ridden on first request and archived."""
    fmt = choose(request, ("json", "csv"), format)
    study_id, case, realization = at
    where = replay.locate(archive, study_id, case, realization)
    every = every or replay.default_every(where)
    artifact = replay.history(archive, where, every, settings.max_history_samples)
    samples = archive.arrays.names(artifact.content_hash)["table"].shape[0]
    stride = every_for(samples, max_points) if max_points else 1
    headers, table = replay.read_history(archive, artifact)
    names = [h.split(" [")[0] for h in headers]
    units = {n: h[len(n) + 2 : -1] if h.endswith("]") else "" for n, h in zip(names, headers, strict=True)}
    keep = list(range(len(names)))
    if columns:
        wanted = [c.strip() for c in columns.split(",") if c.strip()]
        unknown = [c for c in wanted if c not in names]
        if unknown:
            raise invalid_field("columns", f"unknown columns {', '.join(unknown[:5])}; there are {', '.join(names)}")
        keep = [names.index(c) for c in wanted]
    tag = f"{artifact.content_hash}-{stride}-{','.join(map(str, keep))}-{fmt}"
    chosen = [names[i] for i in keep]

    def render():
        kept = envelope(table[:, keep], stride)  # the chosen columns' extremes, bucket by bucket
        if fmt == "csv":
            out = io.StringIO()
            out.write(",".join(headers[i] for i in keep) + "\n")
            np.savetxt(out, kept, delimiter=",", fmt="%.17g")
            return out.getvalue().encode()
        return json_bytes(
            {
                "study": study_id,
                "case": case,
                "realization": realization,
                "every": every,
                "stride": stride,
                "decimation": DECIMATION,
                "samples": int(kept.shape[0]),
                "units": {n: units[n] for n in chosen},
                "columns": {n: kept[:, j].tolist() for j, n in enumerate(chosen)},
            }
        )

    return immutable(request, tag, fmt, render)


# The loads' NASTRAN bulk data is ``bdf``, as in ``sledyne export --format bdf`` and ``POST /models?format=bdf``;
# ``nastran``, its name until issue 17, is still accepted, answered with a ``Deprecation`` header.
LOADS_FORMATS = ("json", "bdf")
DEPRECATED_FORMATS = {"nastran": "bdf"}


@router.get(f"{_REALIZATION}/loads", responses=_content(*LOADS_FORMATS))
def get_loads(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    at: At,
    format: Annotated[
        Literal["json", "bdf", "nastran"] | None,
        Query(description="bdf: NASTRAN FORCE bulk data, one set per slipper (nastran: deprecated name of bdf)"),
    ] = None,
):
    """Inertial load cases (eq. 41) of one realization: for each slipper, at its peak force, the
    d'Alembert load on every mass point, the acceleration vector, and Table 3's strain energy. In the
    complete formulation each grid's load is its six basic components [Fx, Fy, Fz, Mx, My, Mz] and
    ``total_load`` the resultant force [ΣFx, ΣFy, ΣFz]; the bulk data (``bdf``) has FORCE and MOMENT cards."""
    deprecated = format in DEPRECATED_FORMATS
    fmt = choose(request, LOADS_FORMATS, DEPRECATED_FORMATS.get(format, format))
    study_id, case, realization = at
    where = replay.locate(archive, study_id, case, realization)
    artifact = replay.inertial(archive, where)
    meta, a = replay.read_inertial(archive, artifact)
    if fmt == "bdf" and (a["mass_grids"] < 0).any():
        raise conflict("No FE grids", "the study rides a modal model without FE grids: there is no bulk data to write")

    spatial = meta.get("formulation") == "complete"

    def render():
        if fmt == "bdf":
            if spatial:
                from solver.ride.spatial.inertial import force_cards
            else:
                from solver.ride.inertial import force_cards

            lines = [
                f"$ sledyne study {study_id}, case {case}, realization {realization}: inertial load cases, eq. (41)"
            ]
            for s, name in enumerate(meta["slippers"]):
                sid = 101 + s
                lines.append(f"$ SID {sid}: slipper {name} at its peak force, t = {a['times'][s]:.6g} s")
                lines += force_cards(a["mass_grids"].tolist(), a["loads"][s], sid)
            return ("\n".join(lines) + "\n").encode()
        slippers = []
        for s, name in enumerate(meta["slippers"]):
            slippers.append(
                {
                    "slipper": name,
                    "time": float(a["times"][s]),
                    "accelerations": dict(zip(meta["dof_names"], a["accelerations"][s].tolist(), strict=True)),
                    "total_load": a["loads"][s][:, :3].sum(axis=0).tolist() if spatial else float(a["loads"][s].sum()),
                    "strain_energy": float(a["strain_energy"][s]),
                    "loads": [
                        {
                            "grid": int(g) if g >= 0 else None,
                            "station": float(x),
                            "force": p.tolist() if spatial else float(p),
                        }
                        for g, x, p in zip(a["mass_grids"], a["stations"], a["loads"][s], strict=True)
                    ],
                }
            )
        return json_bytes(
            {"study": study_id, "case": case, "realization": realization, "units": meta["units"], "slippers": slippers}
        )

    response = immutable(request, f"{artifact.content_hash}-{fmt}", fmt, render)
    if deprecated:
        response.headers["Deprecation"] = "true"  # RFC 9745
        response.headers["Link"] = f'<{request.url.include_query_params(format="bdf")}>; rel="successor-version"'
    return response


@router.get(f"{_REALIZATION}/deformations", responses=_content("json"))
def get_deformations(
    request: Request,
    _: Reader,
    archive: ArchiveDep,
    at: At,
    slipper: Annotated[str | None, Query(description="only this slipper's load case (F1, F2, A1, A2, …)")] = None,
    format: Annotated[Literal["json"] | None, Query()] = None,
):
    """The FE model's static response to each inertial load case, supported at the slippers: nodal
    displacements (basic T1…R3 per grid), support reactions and the total strain energy (Table 3)."""
    fmt = choose(request, ("json",), format)
    study_id, case, realization = at
    where = replay.locate(archive, study_id, case, realization)
    artifact = replay.inertial(archive, where)
    meta, a = replay.read_inertial(archive, artifact)
    if not meta["has_static"]:
        raise conflict("No FE model", "the study rides a modal model: there is no structure to deform")
    names = meta["slippers"]
    if slipper is not None and slipper not in names:
        raise invalid_field("slipper", f"the sled has slippers {', '.join(names)}")

    def render():
        out = {}
        for s, name in enumerate(names):
            if slipper is not None and name != slipper:
                continue
            d = a["displacements"][s]
            out[name] = {
                "time": float(a["times"][s]),
                "strain_energy": float(a["strain_energy"][s]),
                "max_displacement": float(np.abs(d[:, :3]).max()),
                "displacements": d.tolist(),
                "support_reactions": a["support_reactions"][s].tolist(),
            }
        return json_bytes(
            {
                "study": study_id,
                "case": case,
                "realization": realization,
                "units": meta["units"],
                "grids": a["model_grids"].tolist(),
                "components": ["T1", "T2", "T3", "R1", "R2", "R3"],
                "slippers": out,
            }
        )

    return immutable(request, f"{artifact.content_hash}-{slipper or 'all'}-{fmt}", fmt, render)
