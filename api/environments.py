"""A study case's payload environments, ridden again on demand and archived.

The chunks keep peaks, not histories; the environment at chosen grids (PSD, SRS, g rms and
their P50 / P95/50 / maximum over the case's realizations: ``solver.ride.environments``) is
made when first asked for — each chunk's realizations re-ridden at every step from the study's
entropy and their spawn keys (``archive.replay.prepare_realizations``, the bits the chunk had) —
and archived as an artifact of the case's first run, keyed by the channels and settings; later
requests read it.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from api.problems import conflict, invalid_field, not_found
from api.replay import _cached
from archive.inputs import run_input
from archive.materialize import ride_document
from archive.records import ArtifactRecord, RunStatus
from archive.replay import prepare_realizations
from archive.store import Archive

SPECTRA = ("psd", "rms", "band_rms", "srs_positive", "srs_negative", "peak")


def case_chunks(archive: Archive, study_id: int, case: int) -> list:
    """The case's runs in realization order (404 without any; 409 while one has not succeeded)."""
    archive.get_study(study_id)
    members = sorted(
        (m for m in archive.study_runs(study_id) if m.case_index == case),
        key=lambda m: run_input(m.run.inputs, "chunk")["first_realization"],
    )
    if not members:
        raise not_found(f"study {study_id} has no case {case}")
    for m in members:
        if m.run.status != RunStatus.SUCCEEDED:
            raise conflict("Not computed yet", f"run {m.run.id} of case {case} is {m.run.status.value}")
    return members


def environment(archive: Archive, study_id: int, case: int, channels, settings, rides: int | None,
                limit: int) -> ArtifactRecord:  # fmt: skip
    """The case's environment over its first ``rides`` realizations (all by default; at most ``limit``)."""
    members = case_chunks(archive, study_id, case)
    total = sum(run_input(m.run.inputs, "chunk")["count"] for m in members)
    wanted = total if rides is None else min(rides, total)
    if wanted > limit:
        raise invalid_field(
            "realizations", f"the case has {total} realizations; at most {limit} are re-ridden for an environment"
        )
    key = json.dumps({"channels": [c.name for c in channels], "settings": repr(settings), "rides": wanted})
    kind = f"environment-{case}-{hashlib.sha256(key.encode()).hexdigest()[:16]}"
    return _cached(archive, members[0].run.id, kind, lambda: _compute(archive, members, channels, settings, wanted))


def _compute(archive: Archive, members, channels, settings, wanted: int) -> dict[str, np.ndarray]:
    from solver.ride.environments import combined, ride_environments
    from solver.ride.errors import RideInputError

    parts, notes = [], []
    for m in members:
        chunk = run_input(m.run.inputs, "chunk")
        first, count = chunk["first_realization"], min(chunk["count"], wanted - chunk["first_realization"])
        if count <= 0:
            break
        document = ride_document(archive, run_input(m.run.inputs, "ride"))
        prepared = prepare_realizations(document, int(m.run.seed_entropy), chunk["spawn_offset"] + first, count)
        try:
            parts.append(ride_environments(prepared, channels, settings, number_from=first))
        except RideInputError as exc:
            raise invalid_field(exc.field, str(exc).split(": ", 1)[-1]) from None
        notes = list(prepared.notes)
    env = combined(parts)
    s = env.spectra
    meta = {"channels": [[c.grid, c.direction] for c in env.channels], "realizations": env.realizations,
            "sample_rate": env.sample_rate, "settings": s.settings, "notes": notes + env.notes,
            "bands": [[b.lo, b.hi] for b in s.bands]}  # fmt: skip
    arrays = {name: np.asarray(getattr(s, name)) for name in SPECTRA}
    arrays |= {"psd_frequency": s.psd_frequency, "srs_frequency": s.srs_frequency,
               "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}  # fmt: skip
    return arrays


def read(archive: Archive, artifact: ArtifactRecord):
    """(RideEnvironments, the notes of the ride spec) from an archived environment."""
    from solver.environment.octaves import Band
    from solver.ride.environments import Channel, RideEnvironments, Spectra

    arrays = archive.arrays.get(artifact.content_hash)
    meta = json.loads(arrays.pop("meta_json").tobytes().decode())
    spectra = Spectra(
        arrays["psd_frequency"], arrays["psd"], arrays["rms"], [Band(lo, hi) for lo, hi in meta["bands"]],
        arrays["band_rms"], arrays["srs_frequency"], arrays["srs_positive"], arrays["srs_negative"], arrays["peak"],
        meta["settings"],
    )  # fmt: skip
    channels = [Channel(int(g), d) for g, d in meta["channels"]]
    return RideEnvironments(channels, meta["realizations"], meta["sample_rate"], spectra, meta["notes"])


def parse_channels(grids: str, directions: str):
    from solver.ride.environments import DIRECTIONS, Channel

    try:
        ids = [int(g) for g in grids.split(",") if g.strip()]
    except ValueError:
        raise invalid_field("grids", f"comma-separated grid ids, got {grids!r}") from None
    dirs = [d.strip() for d in directions.split(",") if d.strip()]
    bad = [d for d in dirs if d not in DIRECTIONS]
    if not ids:
        raise invalid_field("grids", "name at least one grid")
    if bad or not dirs:
        raise invalid_field("directions", f"x, y or z, comma-separated; got {directions!r}")
    if len(ids) * len(dirs) > 16:
        raise invalid_field("grids", f"at most 16 channels (grids × directions), got {len(ids) * len(dirs)}")
    return [Channel(g, d) for g in ids for d in dirs]


def parse_settings(q: float, octave: int, fmin: float, fmax: float | None, resolution: float, overlap: float,
                   window: str):  # fmt: skip
    from solver.environment.psd import WelchSettings
    from solver.ride.environments import EnvironmentSettings

    try:
        welch = WelchSettings(resolution=resolution, overlap=overlap, window=window)
    except ValueError as exc:
        field = next((f for f in ("window", "overlap", "resolution") if f in str(exc)), "resolution")
        raise invalid_field(field, str(exc)) from None
    if fmax is not None and not fmax > fmin:
        raise invalid_field("fmax", f"must be above fmin = {fmin:g} Hz")
    return EnvironmentSettings(welch, q, octave, fmin, fmax)
