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
"""

from __future__ import annotations

from pydantic import Field

from archive.settings import QueueSettings

API_PREFIX = "/api/v1"


class ApiSettings(QueueSettings):
    read_requires_key: bool = False
    max_model_bytes: int = Field(16 * 1024 * 1024, ge=1)
    max_spec_bytes: int = Field(1024 * 1024, ge=1)
    max_cases: int = Field(10_000, ge=1)
    max_runs: int = Field(100_000, ge=1)
    max_history_samples: int = Field(2_000_000, ge=1)
    max_environment_rides: int = Field(256, ge=1)
