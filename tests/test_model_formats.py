"""The model-format table (``solver.fe.io``) is the one every entry point reads: a deck the CLI
reads is one the viewer's local upload accepts, whatever NASTRAN suffix it carries."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.fe.io import DECK_SUFFIXES, FORMAT_SUFFIX, load_model, model_format
from web.backend.local import LocalBackend

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"


@pytest.mark.parametrize("suffix", DECK_SUFFIXES)
def test_every_deck_suffix_is_a_bdf_document(suffix):
    assert model_format(f"sled{suffix.upper()}") == "bdf"


def test_a_stored_format_reads_back_under_its_suffix():
    assert {fmt: model_format(f"model{suffix}") for fmt, suffix in FORMAT_SUFFIX.items()} == {
        fmt: fmt for fmt in FORMAT_SUFFIX
    }
    assert model_format("notes.txt") is None


def test_the_viewers_local_backend_accepts_a_blk_deck(tmp_path):
    backend = LocalBackend(tmp_path / "data", examples_dir=None)
    try:
        entry = backend.add_model("mx_forebody_a.blk", DECK.read_bytes())
        assert entry.key.startswith("archive:")
        assert entry.origin == "uploaded"
        assert len(backend.load_model(entry.key).grids) == len(load_model(DECK).grids)
        assert backend.archive.get_model(entry.key.removeprefix("archive:")).format == "bdf"
    finally:
        backend.close()
