"""solver.jit_cache: numba's cache files are dropped when any compiled package's source changes
(numba itself only notices a change to the compiled function's own file), and kept otherwise."""

from __future__ import annotations

from solver.jit_cache import MARKER, drop_stale_caches

PACKAGES = ("ride", "ride/integrators")


def tree(tmp_path):
    for package, source in (("ride", "kernel.py"), ("ride/integrators", "sledyne.py")):
        (tmp_path / package / "__pycache__").mkdir(parents=True)
        (tmp_path / package / source).write_text("x = 1\n")
        for name in ("f-1.py311.nbi", "f-1.py311.1.nbc", "kernel.cpython-311.pyc"):
            (tmp_path / package / "__pycache__" / name).write_bytes(b"compiled")
    return tmp_path


def test_caches_are_dropped_once_for_new_sources_and_kept_while_they_stay(tmp_path):
    root = tree(tmp_path)
    first = drop_stale_caches(root, PACKAGES)  # no marker yet: whatever is there is of unknown sources
    assert sorted(p.name for p in first) == sorted(["f-1.py311.nbi", "f-1.py311.1.nbc"] * 2)
    assert (root / "ride" / "__pycache__" / "kernel.cpython-311.pyc").exists()  # Python's own cache stays
    cache = root / "ride/integrators/__pycache__"
    (cache / "g-3.py311.nbi").write_bytes(b"compiled")
    assert drop_stale_caches(root, PACKAGES) == []  # same sources: numba's files are kept
    assert (cache / "g-3.py311.nbi").exists()
    assert (cache / MARKER).exists()
    (root / "ride" / "kernel.py").write_text("x = 2\n")  # a callee edited, the caller's file not
    assert [p.name for p in drop_stale_caches(root, PACKAGES)] == ["g-3.py311.nbi"]
    assert not (cache / "g-3.py311.nbi").exists()
