"""Rail roughness: the forcing function of the ride (thesis §IV, Table 1; docs/design.md §6)."""

from solver.jit_cache import drop_stale_caches_once

drop_stale_caches_once()  # before any compiled module is imported: numba's cache misses edits to callees
