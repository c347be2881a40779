# V_max inferred from the thesis's own tables (issue 16; docs/calibration.md).
#
#   .venv/bin/sledyne calibrate examples/calibrate_thesis.yaml [--json]
#
# The thesis gives its rail histogram (Table 1) normalized by V_max but never V_max itself; the bundled
# examples ASSUME V_max = 0.1 in. Here V_max is the one unknown and the thesis's Table 2b (Monte Carlo
# profile) at the baseline k_A = k_F = 96·10⁴ lb/in is the data: for each slipper, the rigid-body
# accelerations z̈ and θ̈ at the time of that slipper's peak force. The ride is
# examples/thesis_baseline_ride.yaml's (copied below; the sled is the RECONSTRUCTED MX forebody, its
# modal damping, seed and initial state ASSUMED as there), on a smaller ensemble so that the whole
# calibration runs in about a minute. Units in-lbf-s.
#
# Table 2a (the SLEDYNE profile) is not used: it is another profile's ride. Table 3's strain energies
# are not used: the ensemble does not compute the inertial load case of every ride.
ride:
  formulation: thesis
  model: mx_forebody_a.bdf
  modes: 6
  modal_damping: 0.02                          # ASSUMED
  slippers:
    grids: {F1: 61, F2: 63, A1: 11, A2: 13}
    stiffness: 960000.0                        # lbf/in, the thesis baseline
    gap: 0.125                                 # in
    damping: {kind: appendix_a, bounce_ratio: 0.03, pitch_ratio: 0.03}
  velocity: 24000.0                            # in/s = 2000 ft/s
  duration: 2.001                              # s
  gravity: true
  profile:
    kind: montecarlo                           # Table 1, drawn per slipper (the thesis)
    vmax: 0.1                                  # in: the ASSUMED value, the parameter inferred below
    correlation: slipper
    seed: 1980
  integrator: {method: sledyne, steps_per_station: 10}
  initial: static
  realizations: 100                            # rails per candidate (the same rails for every candidate)
parameters:
  - path: profile.vmax
    bounds: [0.005, 0.2]                       # in
    scale: log
estimator: lognormal
optimizer:
  profile_points: 17                           # the profile-likelihood grid over the bounds
# Tischler (1980) Table 2b, Monte Carlo profile, k_A = k_F = 960000 lb/in: the accelerations at each
# slipper's peak force, printed in in/s²/1e5 (θ̈ in rad/s²/1e5). As printed, signed:
#   slipper  peak time s  z̈        θ̈
#   F1       1.625       -0.9444   -0.0033
#   F2       0.535       -1.260    -0.0071
#   A1       0.884        1.212    -0.0013
#   A2       0.061        0.8307   -0.0174
# The observations are their magnitudes in in/s² and rad/s² (the sign of a peak's acceleration is
# the side of the impact, which the calibration does not model).
observations:
  - {quantity: zdd, slipper: F1, value: 94440.0, label: "Table 2b, 96e4, F1, z̈ = -0.9444e5 in/s²"}
  - {quantity: thetadd, slipper: F1, value: 330.0, label: "Table 2b, 96e4, F1, θ̈ = -0.0033e5 rad/s²"}
  - {quantity: zdd, slipper: F2, value: 126000.0, label: "Table 2b, 96e4, F2, z̈ = -1.260e5 in/s²"}
  - {quantity: thetadd, slipper: F2, value: 710.0, label: "Table 2b, 96e4, F2, θ̈ = -0.0071e5 rad/s²"}
  - {quantity: zdd, slipper: A1, value: 121200.0, label: "Table 2b, 96e4, A1, z̈ = 1.212e5 in/s²"}
  - {quantity: thetadd, slipper: A1, value: 130.0, label: "Table 2b, 96e4, A1, θ̈ = -0.0013e5 rad/s²"}
  - {quantity: zdd, slipper: A2, value: 83070.0, label: "Table 2b, 96e4, A2, z̈ = 0.8307e5 in/s²"}
  - {quantity: thetadd, slipper: A2, value: 1740.0, label: "Table 2b, 96e4, A2, θ̈ = -0.0174e5 rad/s²"}
