# V_max inferred from the thesis's own tables (issue 16; docs/calibration.md).
#
#   .venv/bin/sledyne calibrate examples/calibrate_thesis.yaml [--json]
#
# The thesis gives its rail histogram (Table 1) normalized by V_max but never V_max itself; the bundled
# examples ASSUME V_max = 0.1 in. Here V_max is the one unknown. The data, at the thesis's three slipper
# stiffnesses k_A = k_F = 48, 96 and 192·10⁴ lb/in (three cases of one ride, on the same rails):
#
# - Table 2b (Monte Carlo profile): for each slipper, the rigid-body accelerations z̈ and θ̈ at the time
#   of that slipper's peak force (24 values);
# - the one surviving strain-energy table (Table 3): the total strain energy of the sled under each
#   slipper's inertial load case, eq. (41) (12 values). Its ATTRIBUTION IS UNCERTAIN: the scan prints it
#   under Table 3a's heading (SLEDYNE profile) but its numbers fit the text's description of Table 3b
#   (Monte Carlo) — solver/data/thesis_tables.json's attribution_note. It is used here with the Monte
#   Carlo cases, as Table 3b.
#
# Table 2a is NOT used. It is the SLEDYNE profile's ride (eqs. 42-43): segments of the Holloman
# measurement set drawn at random. Its heights scale with V_max as the Monte Carlo profile's do, so in
# principle it informs V_max — but only through a model of the measurement set, and the set is lost:
# the bundled one is a RECONSTRUCTION whose spatial correlation (AR(1), ρ = 0.9 between neighbouring
# points, solver/data/holloman_reconstructed.json) is an assumption nobody measured, and a rail's
# correlation length sets which modes it excites as much as V_max sets how hard. An estimate from
# Table 2a would be an estimate of V_max given that assumed correlation; docs/calibration.md reports it
# as such, next to this one, and does not combine them.
#
# The ride is examples/thesis_baseline_ride.yaml's (copied below; the sled is the RECONSTRUCTED MX
# forebody, its modal damping, seed and initial state ASSUMED as there), on a smaller ensemble so that
# the calibration runs in a minute or two. Units in-lbf-s.
ride:
  formulation: thesis
  model: mx_forebody_a.bdf
  modes: 6
  modal_damping: 0.02                          # ASSUMED
  slippers:
    grids: {F1: 61, F2: 63, A1: 11, A2: 13}
    stiffness: 960000.0                        # lbf/in, the thesis baseline (each case sets its own)
    gap: 0.125                                 # in
    damping: {kind: appendix_a, bounce_ratio: 0.03, pitch_ratio: 0.03}
  velocity: 24000.0                            # in/s = 2000 ft/s
  duration: 2.001                              # s
  gravity: true
  profile:
    kind: montecarlo                           # Table 1, drawn per slipper (the thesis)
    vmax: 0.1                                  # in: the ASSUMED value, the start of the parameter below
    correlation: slipper
    seed: 1980
  integrator: {method: sledyne, steps_per_station: 10}
  initial: static
  realizations: 100                            # rails per case and candidate (the same rails throughout)
cases:                                         # the thesis's three stiffnesses (§V), the same rails each
  - {name: k48, ride: {slippers: {stiffness: 480000.0}}}
  - {name: k96, ride: {slippers: {stiffness: 960000.0}}}
  - {name: k192, ride: {slippers: {stiffness: 1920000.0}}}
parameters:
  - path: profile.vmax
    bounds: [0.005, 0.2]                       # in
    scale: log
estimator: lognormal
optimizer:
  profile_points: 17                           # the profile-likelihood grid over the bounds
  mcap_points: 25                              # the Monte Carlo adjusted profile's local grid (interval: auto
                                               # picks it here: the raw profile is rough, docs/calibration.md)
# Tischler (1980) Table 2b, Monte Carlo profile: the accelerations at each slipper's peak force, printed
# in in/s²/1e5 (θ̈ in rad/s²/1e5), signed; the observations are their magnitudes in in/s² and rad/s²
# (the sign of a peak's acceleration is the side of the impact, which the calibration does not model).
# Table 3: in-lb, the model's energy unit.
observations:
  # k = 48·10⁴ lb/in: Table 2b (peak time s, z̈, θ̈ as printed, /1e5)
  #   F1  t = 1.98   z̈ = 0.4168   θ̈ = 0.0093
  #   F2  t = 0.917  z̈ = 0.0108   θ̈ = -0.0031
  #   A1  t = 0.864  z̈ = 0.1506   θ̈ = -0.0085
  #   A2  t = 1.148  z̈ = 0.6893   θ̈ = -0.0093
  - {quantity: zdd, slipper: F1, case: k48, value: 41680, label: "Table 2b, 48e4, F1, z̈ = 0.4168e5 in/s²"}
  - {quantity: thetadd, slipper: F1, case: k48, value: 930, label: "Table 2b, 48e4, F1, θ̈ = 0.0093e5 rad/s²"}
  - {quantity: zdd, slipper: F2, case: k48, value: 1080, label: "Table 2b, 48e4, F2, z̈ = 0.0108e5 in/s²"}
  - {quantity: thetadd, slipper: F2, case: k48, value: 310, label: "Table 2b, 48e4, F2, θ̈ = -0.0031e5 rad/s²"}
  - {quantity: zdd, slipper: A1, case: k48, value: 15060, label: "Table 2b, 48e4, A1, z̈ = 0.1506e5 in/s²"}
  - {quantity: thetadd, slipper: A1, case: k48, value: 850, label: "Table 2b, 48e4, A1, θ̈ = -0.0085e5 rad/s²"}
  - {quantity: zdd, slipper: A2, case: k48, value: 68930, label: "Table 2b, 48e4, A2, z̈ = 0.6893e5 in/s²"}
  - {quantity: thetadd, slipper: A2, case: k48, value: 930, label: "Table 2b, 48e4, A2, θ̈ = -0.0093e5 rad/s²"}
  - {quantity: strain_energy, slipper: F1, case: k48, value: 107.545, label: "Table 3 (attribution uncertain), 48e4, F1, in-lb"}
  - {quantity: strain_energy, slipper: F2, case: k48, value: 21.333, label: "Table 3 (attribution uncertain), 48e4, F2, in-lb"}
  - {quantity: strain_energy, slipper: A1, case: k48, value: 108.488, label: "Table 3 (attribution uncertain), 48e4, A1, in-lb"}
  - {quantity: strain_energy, slipper: A2, case: k48, value: 62.634, label: "Table 3 (attribution uncertain), 48e4, A2, in-lb"}
  # k = 96·10⁴ lb/in: Table 2b (peak time s, z̈, θ̈ as printed, /1e5)
  #   F1  t = 1.625  z̈ = -0.9444  θ̈ = -0.0033
  #   F2  t = 0.535  z̈ = -1.26    θ̈ = -0.0071
  #   A1  t = 0.884  z̈ = 1.212    θ̈ = -0.0013
  #   A2  t = 0.061  z̈ = 0.8307   θ̈ = -0.0174
  - {quantity: zdd, slipper: F1, case: k96, value: 94440, label: "Table 2b, 96e4, F1, z̈ = -0.9444e5 in/s²"}
  - {quantity: thetadd, slipper: F1, case: k96, value: 330, label: "Table 2b, 96e4, F1, θ̈ = -0.0033e5 rad/s²"}
  - {quantity: zdd, slipper: F2, case: k96, value: 126000, label: "Table 2b, 96e4, F2, z̈ = -1.26e5 in/s²"}
  - {quantity: thetadd, slipper: F2, case: k96, value: 710, label: "Table 2b, 96e4, F2, θ̈ = -0.0071e5 rad/s²"}
  - {quantity: zdd, slipper: A1, case: k96, value: 121200, label: "Table 2b, 96e4, A1, z̈ = 1.212e5 in/s²"}
  - {quantity: thetadd, slipper: A1, case: k96, value: 130, label: "Table 2b, 96e4, A1, θ̈ = -0.0013e5 rad/s²"}
  - {quantity: zdd, slipper: A2, case: k96, value: 83070, label: "Table 2b, 96e4, A2, z̈ = 0.8307e5 in/s²"}
  - {quantity: thetadd, slipper: A2, case: k96, value: 1740, label: "Table 2b, 96e4, A2, θ̈ = -0.0174e5 rad/s²"}
  - {quantity: strain_energy, slipper: F1, case: k96, value: 113.951, label: "Table 3 (attribution uncertain), 96e4, F1, in-lb"}
  - {quantity: strain_energy, slipper: F2, case: k96, value: 207.163, label: "Table 3 (attribution uncertain), 96e4, F2, in-lb"}
  - {quantity: strain_energy, slipper: A1, case: k96, value: 254.997, label: "Table 3 (attribution uncertain), 96e4, A1, in-lb"}
  - {quantity: strain_energy, slipper: A2, case: k96, value: 289.792, label: "Table 3 (attribution uncertain), 96e4, A2, in-lb"}
  # k = 192·10⁴ lb/in: Table 2b (peak time s, z̈, θ̈ as printed, /1e5)
  #   F1  t = 1.625  z̈ = -1.264   θ̈ = -0.0113
  #   F2  t = 0.394  z̈ = -1.626   θ̈ = -0.0148
  #   A1  t = 0.426  z̈ = 0.7412   θ̈ = -0.0172
  #   A2  t = 1.765  z̈ = 2.847    θ̈ = -0.0012
  - {quantity: zdd, slipper: F1, case: k192, value: 126400, label: "Table 2b, 192e4, F1, z̈ = -1.264e5 in/s²"}
  - {quantity: thetadd, slipper: F1, case: k192, value: 1130, label: "Table 2b, 192e4, F1, θ̈ = -0.0113e5 rad/s²"}
  - {quantity: zdd, slipper: F2, case: k192, value: 162600, label: "Table 2b, 192e4, F2, z̈ = -1.626e5 in/s²"}
  - {quantity: thetadd, slipper: F2, case: k192, value: 1480, label: "Table 2b, 192e4, F2, θ̈ = -0.0148e5 rad/s²"}
  - {quantity: zdd, slipper: A1, case: k192, value: 74120, label: "Table 2b, 192e4, A1, z̈ = 0.7412e5 in/s²"}
  - {quantity: thetadd, slipper: A1, case: k192, value: 1720, label: "Table 2b, 192e4, A1, θ̈ = -0.0172e5 rad/s²"}
  - {quantity: zdd, slipper: A2, case: k192, value: 284700, label: "Table 2b, 192e4, A2, z̈ = 2.847e5 in/s²"}
  - {quantity: thetadd, slipper: A2, case: k192, value: 120, label: "Table 2b, 192e4, A2, θ̈ = -0.0012e5 rad/s²"}
  - {quantity: strain_energy, slipper: F1, case: k192, value: 263.416, label: "Table 3 (attribution uncertain), 192e4, F1, in-lb"}
  - {quantity: strain_energy, slipper: F2, case: k192, value: 666.095, label: "Table 3 (attribution uncertain), 192e4, F2, in-lb"}
  - {quantity: strain_energy, slipper: A1, case: k192, value: 228.741, label: "Table 3 (attribution uncertain), 192e4, A1, in-lb"}
  - {quantity: strain_energy, slipper: A2, case: k192, value: 725.191, label: "Table 3 (attribution uncertain), 192e4, A2, in-lb"}
