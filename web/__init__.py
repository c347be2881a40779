"""The browser viewer (viser): the sled, its modes, a study's rides, load cases and tables.

``app`` serves one viser server with a session per browser; the app owns the tabs and hands them to
the session, a message bus on which panels (``panels``) publish what the engineer picked and
subscribe to what they show. ``backend`` answers the panels' questions from a local archive or from
the HTTP API, alike (docs/design.md §10).

May import: solver, archive and itself (and talk HTTP to the API); never worker, api or cli, nor
a queue library (tests/test_architecture.py).
"""
