"""The ride: SLEDYNE's equations of motion (thesis §II, eqs. 4-41) integrated over a rough rail.

Data flow (one function per arrow):

``ModalModel`` + slipper data  --equations.build_system-->  ``RideSystem`` (M, C, K of eqs. 10-15, 39)
``RideSystem`` + ``RailProfile`` --driver.simulate-->  ``RideResult`` (histories, Table 2's peaks)
``RideResult`` peak accelerations --inertial--> eq. (41) loads --solver.fe.static--> Table 3's energy

The driver owns time, profiles, peaks and decimation; the integrators (``integrators/``) only
advance the state. Both share the types of ``problem.py`` (the integrators never import the
driver), and the compiled batch kernel (``kernel.py``), whose named arguments are ``records.py``'s,
evaluates eq. (33) for many rail realizations at once.
"""

from solver.jit_cache import drop_stale_caches_once
from solver.ride.errors import RideDivergenceError, RideInputError

drop_stale_caches_once()  # before any compiled module is imported: numba's cache misses edits to callees

__all__ = ["RideDivergenceError", "RideInputError"]
