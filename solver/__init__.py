"""sledyne's numerics: FE model and NASTRAN decks, modes, rail profiles, the ride, studies.

A library usable without any server (other range tools embed it). The data flow, one module per
arrow (docs/design.md §1-§2): deck -> ``StructuralModel`` (``fe.io``, ``fe.bdf``) -> ``ModalModel``
(``fe.modal_model``) -> ``RideSpec`` -> ``RideSystem`` + ``RailProfile`` (``ride.spec``,
``ride.equations``, ``rail.spec``) -> ``EnsembleResult`` / ``RideResult`` (``ride.driver``) ->
inertial loads and strain energy (``ride.inertial``) -> a study's statistics and tables (``study``).

May import: itself, the standard library, numpy, scipy, numba (with its llvmlite), pydantic and
PyYAML; never archive, worker, api, web or cli, nor any web, queue or database library
(tests/test_architecture.py).
"""

__version__ = "0.1.0"
