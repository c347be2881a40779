"""What every tab's panel starts from: its session, the GUI it adds to, its quiet refills.

A panel is built inside its tab by ``Session.build`` and filled in by ``start`` once every tab
exists, so that what one panel publishes on filling in reaches the others. Panels talk to each
other only through the session's topics; none imports another.
"""

from __future__ import annotations

import threading

from web.controls import Choices
from web.session import Session


class Panel:
    status = None  # the panel's markdown line for progress and refusals, made where its layout wants it

    def __init__(self, session: Session):
        self.session = session
        self.gui = session.gui
        self.choices = Choices()
        self._lock = threading.Lock()

    def start(self) -> None:
        """Fill in from the backend (the first model, the newest study); most panels wait for a topic."""

    def say(self, text: str) -> None:
        self.status.content = text
