"""The viewer's tabs, one panel each, and the pieces they share (``base.Panel``, ``pickers``).

Panels import the session and the shared pieces, never each other; ``web.app`` lists them.
"""
