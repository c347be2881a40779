"""solver.fe.model_cache: one read and one modal solve per model content, whatever path or thread asks."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

import solver.fe.io as fe_io
from solver.fe import model_cache

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"
GRIDS = (("A1", 11), ("A2", 13), ("F1", 61), ("F2", 63))


@pytest.fixture
def reads(monkeypatch):
    """The model files read (every call of solver.fe.io.load_model), with an empty cache."""
    model_cache.clear()
    seen: list[str] = []
    real = fe_io.load_model

    def counting(path, *a, **k):
        seen.append(str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(fe_io, "load_model", counting)
    yield seen
    model_cache.clear()


def test_a_copy_of_the_same_bytes_is_the_same_entry_with_its_own_source(tmp_path, reads):
    copy = tmp_path / "5539d7.bdf"
    shutil.copy(DECK, copy)
    model_a, modal_a = model_cache.model_and_modes(DECK, GRIDS, 6)
    model_b, modal_b = model_cache.model_and_modes(copy, GRIDS, 6)
    assert reads == [str(DECK)]
    assert model_b is model_a
    np.testing.assert_array_equal(modal_b.frequencies_hz, modal_a.frequencies_hz)
    assert (modal_a.source, modal_b.source) == (str(DECK), str(copy))


def test_threads_missing_at_once_wait_for_one_read(reads):
    results = []
    start = threading.Barrier(4)

    def ask():
        start.wait()
        results.append(model_cache.model_and_modes(DECK, GRIDS, 6))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(reads) == 1
    assert all(r[0] is results[0][0] for r in results)


def test_new_bytes_at_the_same_path_are_read_again(tmp_path, reads):
    deck = tmp_path / "sled.bdf"
    shutil.copy(DECK, deck)
    _, before = model_cache.model_and_modes(deck, GRIDS, 6)
    text = deck.read_text()
    deck.write_text(text.replace("$", "$ edited:", 1) if "$" in text else "$ edited\n" + text)
    _, after = model_cache.model_and_modes(deck, GRIDS, 6)
    assert len(reads) == 2
    np.testing.assert_allclose(after.frequencies_hz, before.frequencies_hz, rtol=1e-12)
    _, four = model_cache.model_and_modes(deck, GRIDS, 4)  # another analysis of the model already read
    assert len(reads) == 2
    np.testing.assert_allclose(four.frequencies_hz, after.frequencies_hz[:4], rtol=1e-9)
