"""The suite's shared fixtures, registered here so that no test file imports a fixture by name.

``archive_backends`` defines the archive fixtures (``settings``: an empty archive on SQLite and on
PostgreSQL; ``archive``: that archive opened), loaded as a plugin for every test module. The helper
modules beside this file (``archive_backends``, ``service_support``, ``study_support``,
``web_support``) also hold plain functions and constants, which tests import as usual.
"""

pytest_plugins = ["archive_backends"]
