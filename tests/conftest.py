"""The suite's shared fixtures, registered here so that no test file imports a fixture by name.

``archive_backends`` defines the archive fixtures (``settings``: an empty archive on SQLite and on
PostgreSQL; ``archive``: that archive opened), loaded as a plugin for every test module. The helper
modules beside this file (``archive_backends``, ``service_support``, ``study_support``,
``web_support``) also hold plain functions and constants, which tests import as usual.
"""

import os

pytest_plugins = ["archive_backends"]

# The suite rides its 3-D sleds with the generic compiled evaluation, one compilation for every sled.
# The default ``fast`` kernel is generated and compiled once per sled (its matrices are constants of
# the code, ~13 s each): a clean-clone CI run compiled 16 of them, about 3.5 minutes of its 18. The
# generated kernels are tested against the generic one where that is the point
# (tests/test_ride_spatial_fast.py), and tests/test_ride_spatial_ride.py rides the default.
os.environ.setdefault("SLEDYNE_RIDE3D_KERNEL", "generic")
