# The thesis's baseline ride (Tischler 1980, §V): the MX forebody configuration A sled at
# v = 2000 ft/s for t_f = 2.001 s over a Monte Carlo rail, slipper stiffness k_A = k_F = 96·10⁴ lb/in,
# slipper gap ε = 1/8 in, six retained modes, Appendix A damping with ξ_z = ξ_θ = 0.03.
#
#   .venv/bin/sledyne ride examples/thesis_baseline_ride.yaml
#   .venv/bin/sledyne ride examples/thesis_baseline_ride.yaml --json --history ride.csv --nastran loads/
#
# Units are the model's, in-lbf-s: lbf/in, in, in/s, s.
# ASSUMED (not in the thesis): the sled model itself (examples/mx_forebody_a.md), the modal damping
# ξ_j = 0.02, the seed, no aerodynamic loads (Holloman's thrust/drag/lift tables are not in the
# thesis; see `aero` below to add some), and the initial state (at rest on the slippers).
# V_max = 0.0243 in is INFERRED from the thesis's own tables (sledyne calibrate
# examples/calibrate_thesis.yaml; docs/calibration.md), 95 % interval [0.0221, 0.0266] in,
# on this reconstructed sled (solver.rail.table1.THESIS_VMAX_INCHES).
formulation: thesis                          # the planar 1980 equations (bounce, pitch, modes)
model: mx_forebody_a.bdf
modes: 6
modal_damping: 0.02
slippers:
  grids: {F1: 61, F2: 63, A1: 11, A2: 13}     # from the deck's SLIPPERS comment / SPC 1
  stiffness: 960000.0                          # k, lbf/in (thesis baseline; also 480000, 1920000)
  gap: 0.125                                   # ε, in
  damping: {kind: appendix_a, bounce_ratio: 0.03, pitch_ratio: 0.03}
velocity: 24000.0                              # in/s = 2000 ft/s
duration: 2.001                                # s
gravity: true
profile:
  kind: montecarlo                             # Table 1, drawn per slipper (the thesis)
  vmax: 0.0243                                 # in, INFERRED: vmax_source says from what
  vmax_source: "inferred from the thesis's own tables (Tables 2b and 3 at three stiffnesses, on the reconstructed sled: examples/calibrate_thesis.yaml), 95 % interval [0.0221, 0.0266] in (Monte Carlo adjusted profile; docs/calibration.md)"
  correlation: slipper
  seed: 1980
integrator:
  method: sledyne                              # AB4/AM4 PECE, RK4 start, 10 steps per station
  steps_per_station: 10
initial: static
history:
  every: 10                                    # one sample per profile station
# aero:                                        # quasi-steady loads (docs/design.md §5), example shape only
#   times: [0.0, 2.001]
#   thrust: [60000.0, 60000.0]                 # lbf, forward, at thrust_height
#   drag: [20000.0, 25000.0]                   # lbf, aft, at drag_height
#   lift: [0.0, 0.0]
#   lift_station: 60.0
#   thrust_height: 8.0
#   drag_height: 15.0
#   cg_height: 12.0
