"""The Model and Study dropdowns, written once for the panels that offer them.

A picker lists the backend's entries, keeps the engineer's pick when the list is read again, and
jumps to a new entry when another panel announces it ("models-changed" after an upload,
"studies-changed" when a submitted study finishes). The study picker also loads the picked
study's results, publishes the pick as "study", and follows the study another panel picks, so
the Ride and Study tabs show the same one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from operator import attrgetter
from typing import Any

from web.backend.base import BackendError, StudyData, StudyEntry
from web.panels.base import Panel


class Picker:
    def __init__(
        self,
        panel: Panel,
        dropdown,
        *,
        listing: Callable[[], Sequence[Any]],
        key: Callable[[Any], Any],
        label: Callable[[Any], str],
        announced_by: str,
        on_refill: Callable[[bool], None],
        on_empty: Callable[[], None],
        keep: Callable[[], str | None] = lambda: None,
    ):
        """``on_refill(changed)`` runs after every successful read, ``changed`` when the pick moved
        (or was asked for); ``keep()``: the label to keep when none is asked for (None: the current)."""
        self.panel = panel
        self.dropdown = dropdown
        self.entries: list = []
        self._listing, self._key, self._label, self._keep = listing, key, label, keep
        self._on_refill, self._on_empty = on_refill, on_empty
        panel.session.subscribe(announced_by, lambda key: self.refresh(select=key))

    def refresh(self, select=None) -> None:
        """Read the list again; pick the entry whose key is ``select`` when there is one."""
        try:
            self.entries = list(self._listing())
        except BackendError as exc:
            self.panel.say(f"⚠ {exc}")
            if not self.entries:  # not "(loading…)" for ever: say there is nothing to pick
                self.panel.choices.refill(self.dropdown, ["(none: see the message below)"])
            return
        if not self.entries:
            self._on_empty()
            return
        wanted = next((self._label(e) for e in self.entries if self._key(e) == select), None)
        labels = [self._label(e) for e in self.entries]
        changed = self.panel.choices.refill(self.dropdown, labels, keep=wanted or self._keep())
        self._on_refill(changed or wanted is not None)

    def selected(self):
        """The entry the dropdown shows (None before the first read)."""
        return next((e for e in self.entries if self._label(e) == self.dropdown.value), None)


def model_picker(
    panel: Panel, *, on_refill: Callable[[bool], None], on_empty: Callable[[], None], hint: str | None = None
) -> Picker:
    """The Model dropdown: bundled examples, archived and uploaded decks, by title."""
    dropdown = panel.gui.add_dropdown("Model", ("(loading…)",), hint=hint)
    return Picker(
        panel, dropdown, listing=lambda: panel.session.backend.list_models(), key=attrgetter("key"),
        label=attrgetter("title"), announced_by="models-changed", on_refill=on_refill, on_empty=on_empty,
    )  # fmt: skip


class StudyPicker(Picker):
    def __init__(
        self,
        panel: Panel,
        *,
        on_pick: Callable[[StudyEntry, StudyData], None],
        empty: str,
        ridden_only: bool = False,
    ):
        """``on_pick(entry, data)`` after the picked study's results are read; ``empty``: what the
        panel says when there is no study; ``ridden_only``: list only studies with runs."""
        self.data: StudyData | None = None
        self._on_pick = on_pick
        self._ridden_only = ridden_only
        super().__init__(
            panel, panel.gui.add_dropdown("Study", ("(none)",)), listing=self._studies, key=attrgetter("id"),
            label=attrgetter("label"), announced_by="studies-changed", on_refill=lambda changed: self.pick(),
            on_empty=lambda: panel.say(empty), keep=self._kept,
        )  # fmt: skip
        panel.choices.on_change(self.dropdown, lambda user: self.pick())
        panel.session.subscribe("study", self._follow)

    def _studies(self) -> list[StudyEntry]:
        studies = self.panel.session.backend.list_studies()
        return [s for s in studies if s.n_runs] if self._ridden_only else studies

    def _kept(self) -> str:
        """Until a study is shown, the newest; then the one shown."""
        return self.dropdown.value if self.data is not None else self.entries[-1].label

    def _follow(self, study_id: int) -> None:
        entry = next((s for s in self.entries if s.id == study_id), None)
        if entry is not None and self.dropdown.value != entry.label:
            with self.panel.choices.quiet(self.dropdown):
                self.dropdown.value = entry.label
            self.pick()

    def pick(self) -> None:
        """Read the results of the study the dropdown shows, announce it, hand it to the panel."""
        entry = self.selected()
        if entry is None:
            return
        try:
            data = self.panel.session.backend.study_data(entry.id)
        except BackendError as exc:
            self.panel.say(f"⚠ {exc}")
            return
        self.data = data
        self.panel.session.publish("study", entry.id)
        self._on_pick(entry, data)


class StudyView(Panel):
    """A panel built around a study picker (the Ride and Study tabs): it shows the picked study."""

    studies: StudyPicker

    @property
    def data(self) -> StudyData | None:
        return self.studies.data

    def start(self) -> None:
        self.studies.refresh()
