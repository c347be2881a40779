"""The ride in three dimensions (docs/design.md §12): the sled reduced by Craig–Bampton at its
slippers, each slipper gripping its railhead vertically and, where it has side stiffness, laterally.

``system`` builds the equations' matrices and contacts from a structural model; ``linearized``
analyses them with every contact engaged (``sledyne system``).
"""
