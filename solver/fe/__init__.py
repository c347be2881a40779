"""The structural model and its finite elements: NASTRAN decks in and out, assembly, modes, statics.

Everything the ride needs of a sled before it rides: the model (``model``), its elements, the deck
reader and writer (``bdf``), and the modal model built from it (``modal_model``; docs/design.md §4).
"""
