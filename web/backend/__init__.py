"""Where the viewer's models and results come from: a local archive, or the HTTP API.

* ``web.backend.base``: the records both backends answer in (``Backend`` is the protocol the panels
  call), and the bookkeeping they share.
* ``web.backend.local.LocalBackend`` (``sledyne view --data DIR``) reads and writes the archive
  directly and runs submitted studies in this process, with the same task body the workers run.
* ``web.backend.http.ApiBackend`` (``sledyne view --api URL``) talks to ``/api/v1``; its errors are
  the API's problem+json ``detail``, word for word.

This file imports neither: ``web.app`` picks the backend, and each backend imports ``base``.
"""
