"""The bundled MX-forebody-configuration-A–like sled, built from one set of numbers (docs/design.md §9).

``design`` holds every assumption, ``layout`` the grids, elements and card data, ``native`` the
``StructuralModel``, ``deck`` the NASTRAN-95 deck, ``report`` the modes and the document's tables;
``examples/build_mx_forebody.py`` runs them.
"""
