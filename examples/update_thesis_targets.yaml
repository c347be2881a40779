# sledyne update examples/mx_forebody_a.bdf --targets examples/update_thesis_targets.yaml
# Tischler (1980) Fig. 10: lambda1 ~ 103 Hz, lambda6 = 212 Hz (the only two frequencies the thesis
# gives; see docs/model-updating.md). Free parameters are physical: the floor's and the roof's
# sandwich faces (PQUAD1 FACES: membrane thickness and bending inertia together, core kept), the
# floor's payload/core mass per area (NSM) and the posts' area (PROD A, bulkhead direct stress).
modes:
  - {frequency_hz: 103.0, mode: 1}
  - {frequency_hz: 212.0, mode: 6}
parameters:
  - {card: PQUAD1, id: 1, field: FACES, bounds: [0.5, 2.0]}
  - {card: PQUAD1, id: 2, field: FACES, bounds: [0.5, 2.0]}
  - {card: PQUAD1, id: 1, field: NSM, bounds: [0.5, 2.0]}
  - {card: PROD, id: 5, field: A, bounds: [0.5, 2.0]}
