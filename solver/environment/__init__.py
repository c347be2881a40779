"""Payload environments from acceleration histories: PSD, SRS and their levels over an ensemble.

One concept per module (docs/environments.md):

* ``octaves`` — 1/n-octave frequency grids and bands;
* ``psd`` — the one-sided acceleration PSD by Welch's method, overall and band rms;
* ``srs`` — the shock response spectrum by Smallwood's ramp-invariant recursive filter;
* ``levels`` — P50, P95/50 and the maximum over realizations, and a test spectrum's margin in dB;
* ``records`` — a measured accelerometer CSV: one channel, uniform sampling, the unit in g.

numpy, scipy and numba (the SRS kernel) only: other range tools embed these without the ride,
the archive or a server.
"""
