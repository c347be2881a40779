"""The ``sledyne`` command: one module per subcommand, each with ``register`` and ``run`` (``main``).

It is the top of the layers (docs/design.md §2) and may import any package of the project: the
solver for ``modes``, ``static``, ``profile`` and ``ride``; the archive for ``study``, ``report``
and ``export``; the worker, the API and the viewer for ``worker``, ``serve`` and ``view``.
No other package imports it (tests/test_architecture.py).
"""
