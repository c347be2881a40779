# The thesis study with 1,000 rail realizations per case: the distributions of peak slipper
# forces and strain energies the thesis could not compute (its conclusion 4).
#
#
#   .venv/bin/sledyne study examples/thesis_ensemble.yaml
#
# ASSUMED (not in the thesis): the sled model (examples/mx_forebody_a.md), modal damping 0.02,
# no aerodynamic loads, the seed. The rail data are the RECONSTRUCTED Holloman
# set (solver/data/holloman_reconstructed.json): the thesis's 430 measurements are not public.
# V_max = 0.0243 in is INFERRED from the thesis's own tables (sledyne calibrate
# examples/calibrate_thesis.yaml; docs/calibration.md), 95 % interval [0.0221, 0.0266] in,
# on this reconstructed sled.
name: thesis-ensemble
description: the thesis study with 1000 Monte Carlo realizations per case (its conclusion 4)
base:
  formulation: thesis                          # the planar 1980 equations (bounce, pitch, modes)
  model: mx_forebody_a.bdf
  modes: 6
  modal_damping: 0.02
  slippers:
    grids: {F1: 61, F2: 63, A1: 11, A2: 13}
    stiffness: 960000.0
    gap: 0.125
    damping: {kind: appendix_a, bounce_ratio: 0.03, pitch_ratio: 0.03}
  velocity: 24000.0
  duration: 2.001
  gravity: true
  profile: {kind: montecarlo, vmax: 0.0243, vmax_source: &vmax_source "inferred from the thesis's own tables (Tables 2b and 3 at three stiffnesses, on the reconstructed sled: examples/calibrate_thesis.yaml), 95 % interval [0.0221, 0.0266] in (Monte Carlo adjusted profile; docs/calibration.md)", correlation: slipper}
  integrator: {method: sledyne, steps_per_station: 10}
  initial: static
grid:
  - name: k
    path: slippers.stiffness
    values: [480000.0, 960000.0, 1920000.0]
  - name: profile
    path: profile
    values:
      - {kind: sledyne, vmax: 0.0243, vmax_source: *vmax_source}
      - {kind: montecarlo, vmax: 0.0243, vmax_source: *vmax_source, correlation: slipper}
realizations: 1000
seed: 1980
tables: thesis
