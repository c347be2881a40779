"""The service's settings: the archive's and the queue's (``archive.settings.QueueSettings``) plus
the API's own, all environment variables with defaults, so the API, the workers and the viewer that
read the same ``SLEDYNE_*`` variables share one archive and one broker.

    SLEDYNE_READ_REQUIRES_KEY     false     reading the archive needs an API key too
    SLEDYNE_MAX_MODEL_BYTES       16 MiB    largest model upload (413 beyond)
    SLEDYNE_MAX_SPEC_BYTES        1 MiB     largest study spec (413 beyond)
    SLEDYNE_MAX_CASES             10000     cases one study may expand to (422 beyond)
    SLEDYNE_MAX_RUNS              100000    chunks one study may plan (422 beyond)
    SLEDYNE_MAX_HISTORY_SAMPLES   2000000   samples one history may hold (422 beyond)
    SLEDYNE_MAX_ENVIRONMENT_RIDES 256       realizations one case's environment re-rides (422 beyond)

A study's cost is estimated at submit from its spec and its model (``api.spec_checks.check_cost``)
and refused beyond these (422 naming the field that drives it, and the limit):

    SLEDYNE_MAX_RIDE_STEPS        20000000  integration steps of one ride (t_f·steps_per_station·v_max/Δ,
                                            ×(2^(r+1)−1) for converged's r refinements); the thesis ride: 49 000
    SLEDYNE_MAX_STUDY_WORK        1e12      steps × degrees of freedom × realizations, summed over the cases
                                            (≈ 2 core-hours at the batch kernel's ~1.5e8 per second)
    SLEDYNE_MAX_CHUNK_BYTES       2 GiB     memory of one chunk's rails: stations × tracks × realizations × 8 B
    SLEDYNE_MAX_HISTORY_BYTES     1 GiB     one ride's written history: buckets of history.every steps ×
                                            columns × 8 B (a bucket is two rows, its min and max)
    SLEDYNE_MAX_MODES             200       retained modes (and no more than the model has)
    SLEDYNE_MAX_VELOCITY_M_S      10000     downtrack speed, m/s (in the model's length unit via
                                            solver.units; the sled record is 2 885 m/s)
    SLEDYNE_MAX_ROUGHNESS_M       1.0       a profile's vmax / heights, m (likewise; the thesis: 0.1 in)
    SLEDYNE_MAX_LOAD              1e9       |thrust|, |drag|, |lift| in the model's force unit (lbf or N)

Per owner, at submit (``api.fairness``; docs/service.md, "Fairness, rate limits and quotas"):

    SLEDYNE_SUBMIT_RATE           60        submissions (POST /studies, …/rerun) per window and owner,
                                            counted in Redis across API processes; 429 + Retry-After
                                            beyond; 0 for no limit
    SLEDYNE_SUBMIT_RATE_WINDOW_S  60        the rate limit's (fixed) window, seconds
    SLEDYNE_RIDE_QUOTA            1000000   rides an owner may have queued or running (429 beyond; a
                                            study larger than all of it, 422); 0 for no quota

Who may reach the API from where (``api.origins``; docs/service.md, "A shared deployment"):

    SLEDYNE_ALLOWED_HOSTS         127.0.0.1,localhost,::1   Host header names served (any port); others
                                            are refused with 400 (DNS rebinding); ``*.example.org``
                                            for a domain, ``*`` for any
    SLEDYNE_CORS_ORIGINS          http://127.0.0.1:*,http://localhost:*,http://[::1]:*   browser
                                            origins (scheme://host[:port], ``:*`` any port) allowed to
                                            call the API from their pages; empty for none
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import NoDecode

from archive.settings import QueueSettings

API_PREFIX = "/api/v1"
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
LOOPBACK_ORIGINS = ("http://127.0.0.1:*", "http://localhost:*", "http://[::1]:*")


class ApiSettings(QueueSettings):
    read_requires_key: bool = False
    max_model_bytes: int = Field(16 * 1024 * 1024, ge=1)
    max_spec_bytes: int = Field(1024 * 1024, ge=1)
    max_cases: int = Field(10_000, ge=1)
    max_runs: int = Field(100_000, ge=1)
    max_history_samples: int = Field(2_000_000, ge=1)
    max_environment_rides: int = Field(256, ge=1)
    max_ride_steps: int = Field(20_000_000, ge=1)
    max_study_work: float = Field(1e12, gt=0)
    max_chunk_bytes: int = Field(2 * 1024**3, ge=1)
    max_history_bytes: int = Field(1024**3, ge=1)
    max_modes: int = Field(200, ge=1)
    max_velocity_m_s: float = Field(10_000.0, gt=0)
    max_roughness_m: float = Field(1.0, gt=0)
    max_load: float = Field(1e9, gt=0)
    # Per owner: generous defaults that only stop a runaway script (docs/service.md).
    submit_rate: int = Field(60, ge=0)
    submit_rate_window_s: float = Field(60.0, gt=0)
    ride_quota: int = Field(1_000_000, ge=0)
    # Comma-separated in the environment (NoDecode: not JSON).
    allowed_hosts: Annotated[list[str], NoDecode] = Field(default_factory=lambda: list(LOOPBACK_HOSTS))
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=lambda: list(LOOPBACK_ORIGINS))

    @field_validator("allowed_hosts", "cors_origins", mode="before")
    @classmethod
    def _comma_separated(cls, value):
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        return value
