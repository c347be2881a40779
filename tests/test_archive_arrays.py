"""Content-addressed HDF5 array files: identity, idempotency, round trip, partial reads, integrity."""

import hashlib
import json
import os

import h5py
import numpy as np
import pytest

from archive.arrays import ArrayIntegrityError, ArrayStore, arrays_hash


@pytest.fixture
def store(tmp_path):
    return ArrayStore(tmp_path / "arrays")


def sample():
    rng = np.random.default_rng(1)
    return {
        "z": rng.standard_normal(5000),
        "slipper_force": rng.standard_normal((4, 5000)).astype(np.float32),
        "contact": rng.random((4, 5000)) < 0.3,
        "stations": np.arange(12, dtype=np.int64),
        "modal": (rng.standard_normal(3) + 1j * rng.standard_normal(3)),
        "gap": np.float64(0.0625),  # 0-d
        "empty": np.zeros((0, 3)),
    }


def test_the_hash_is_of_the_canonical_content_spelled_out():
    """Recomputed here from the documented layout (domain tag; per array in name order: header length,
    JSON [name, little-endian dtype, shape], byte count, C-order little-endian bytes)."""
    arrays = {"b": np.array([[1, 2], [3, 4]], dtype=">i2"), "a": np.array([0.5, -1.0])}
    h = hashlib.sha256(b"sledyne-arrays-v1\0")
    for name, dtype, a in (("a", "<f8", arrays["a"]), ("b", "<i2", arrays["b"])):
        header = json.dumps([name, dtype, list(a.shape)], separators=(",", ":")).encode()
        data = a.astype(dtype).tobytes(order="C")
        h.update(len(header).to_bytes(8, "little") + header + len(data).to_bytes(8, "little") + data)
    assert arrays_hash(arrays) == h.hexdigest()


def test_same_values_same_hash_whatever_the_order_layout_or_byte_order():
    a = np.arange(12.0).reshape(3, 4)
    base = arrays_hash({"x": a, "y": np.arange(3)})
    assert arrays_hash({"y": np.arange(3), "x": a}) == base  # dict order
    assert arrays_hash({"x": np.asfortranarray(a), "y": np.arange(3)}) == base  # memory layout
    assert arrays_hash({"x": a.astype(">f8"), "y": np.arange(3)}) == base  # byte order
    assert arrays_hash({"x": a.copy(), "y": np.arange(3)}) == base
    # …and any change of name, dtype, shape or value is a different identity.
    assert arrays_hash({"x2": a, "y": np.arange(3)}) != base
    assert arrays_hash({"x": a.astype(np.float32), "y": np.arange(3)}) != base
    assert arrays_hash({"x": a.reshape(4, 3), "y": np.arange(3)}) != base
    b = a.copy()
    b[2, 3] = np.nextafter(b[2, 3], np.inf)
    assert arrays_hash({"x": b, "y": np.arange(3)}) != base


def test_round_trip_keeps_dtype_shape_and_bits(store):
    arrays = sample()
    stored = store.put(arrays)
    assert stored.path == f"{stored.content_hash[:2]}/{stored.content_hash}.h5"
    assert store.path(stored.content_hash).stat().st_size == stored.size
    back = store.get(stored.content_hash, verify=True)
    assert sorted(back) == sorted(arrays)
    for name, a in arrays.items():
        a = np.asarray(a)
        assert back[name].dtype == a.dtype, name
        assert back[name].shape == a.shape, name
        np.testing.assert_array_equal(back[name], a)
    info = store.names(stored.content_hash)
    assert info["slipper_force"].shape == (4, 5000)
    assert info["gap"].shape == ()


def test_writing_the_same_content_twice_is_a_no_op(store):
    first = store.put(sample())
    path = store.path(first.content_hash)
    stat = path.stat()
    again = store.put(dict(reversed(list(sample().items()))))
    assert again == first
    assert path.stat().st_ino == stat.st_ino
    assert path.stat().st_mtime_ns == stat.st_mtime_ns
    files = [p for p in store.root.rglob("*") if p.is_file()]
    assert files == [path]  # one file, no temporaries left


def test_partial_reads(store):
    arrays = sample()
    h = store.put(arrays).content_hash
    np.testing.assert_array_equal(store.read(h, "z", np.s_[::10]), arrays["z"][::10])
    np.testing.assert_array_equal(
        store.read(h, "slipper_force", np.s_[2, 1000:2000]), arrays["slipper_force"][2, 1000:2000]
    )
    np.testing.assert_array_equal(store.read(h, "stations"), arrays["stations"])
    assert store.read(h, "gap") == 0.0625
    with pytest.raises(KeyError, match="no array 'nope'"):
        store.read(h, "nope")


class CountingFile:
    """A read-only file object that counts the bytes HDF5 asks for (h5py's file-object driver)."""

    def __init__(self, path):
        self._f = open(path, "rb")  # noqa: SIM115 - closed by the test
        self.bytes_read = 0

    def read(self, n=-1):
        data = self._f.read(n)
        self.bytes_read += len(data)
        return data

    def readinto(self, buffer):
        n = self._f.readinto(buffer)
        self.bytes_read += n
        return n

    def seek(self, *args):
        return self._f.seek(*args)

    def tell(self):
        return self._f.tell()

    def close(self):
        self._f.close()


def test_the_layout_lets_a_strided_read_skip_the_rest_of_the_file(store):
    """An 80 MB file of two arrays; every 100 000th value of one of them costs HDF5 a few kB of reads
    (metadata and the selected elements), not the file: the store writes contiguous, uncompressed
    datasets, which HDF5 reads by hyperslab. Measured through a byte-counting file object: 1.5 kB."""
    big = {"a": np.arange(5_000_000, dtype=np.float64), "b": np.zeros(5_000_000)}
    h = store.put(big).content_hash
    expected = np.arange(0, 5_000_000, 100_000, dtype=np.float64)
    np.testing.assert_array_equal(store.read(h, "a", np.s_[::100_000]), expected)
    counting = CountingFile(store.path(h))
    try:
        with h5py.File(counting, "r") as f:
            assert f["a"].chunks is None
            assert f["a"].compression is None
            np.testing.assert_array_equal(f["a"][::100_000], expected)
    finally:
        counting.close()
    assert counting.bytes_read < 100_000  # of 80 MB


def test_a_corrupted_file_is_detected(store):
    h = store.put({"x": np.arange(1000.0)}).content_hash
    path = store.path(h)
    with h5py.File(path, "r+") as f:  # tamper behind the store's back
        f["x"][10] = -1.0
    assert store.read(h, "x")[10] == -1.0  # plain reads trust the immutable file…
    with pytest.raises(ArrayIntegrityError):
        store.get(h, verify=True)  # …verification does not


def test_orphaned_temporary_files_are_removed(store):
    store.put({"x": np.arange(3.0)})
    orphan = next(store.root.iterdir()) / ".tmp-deadbeef.h5"
    orphan.write_bytes(b"half a file")
    assert store.remove_temporaries(older_than_s=3600) == 0  # too young: may belong to a live writer
    old = orphan.stat().st_mtime - 7200
    os.utime(orphan, (old, old))
    assert store.remove_temporaries(older_than_s=3600) == 1
    assert not orphan.exists()


@pytest.mark.parametrize(
    "arrays, error",
    [
        ({"": np.zeros(2)}, ValueError),
        ({"a/b": np.zeros(2)}, ValueError),
        ({"names": np.array(["a", "b"])}, TypeError),
        ({"objects": np.array([1, None], dtype=object)}, TypeError),
    ],
)
def test_bad_arrays_are_refused(store, arrays, error):
    with pytest.raises(error):
        store.put(arrays)
    assert not store.root.exists() or not any(store.root.rglob("*.h5"))


def test_unknown_hash(store):
    with pytest.raises(KeyError):
        store.get("0" * 64)
    with pytest.raises(ValueError):
        store.path("../../etc/passwd")
