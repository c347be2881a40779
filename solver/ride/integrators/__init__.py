"""Integrators plugged into the ride driver: one module each, importing only the ride's shared types
(``problem``, ``records``) and the kernel, never the driver.

Each declares its options (an ``problem.IntegratorOptions`` model with its ``method``) and an entry
``integrate(problem, options, run_lanes, seeds)``. ``run_lanes(fn)`` is the driver's: it calls
``fn(batch) -> LaneOutputs`` for each batch of realizations (in threads) and returns
``[(batch, outputs)]``; the integrator turns that into an ``EnsembleResult`` with
``problem.assemble``. The driver keeps the registry (``driver.INTEGRATORS``).
"""
