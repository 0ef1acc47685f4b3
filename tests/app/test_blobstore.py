import hashlib
import os

import pytest

from app.blobstore import BlobCorruptedError, BlobNotFoundError, BlobStore


@pytest.fixture
def blobs(tmp_path):
    store = BlobStore(tmp_path / "blobs")
    store.ensure_root()
    return store


def test_put_returns_the_sha256_and_lays_files_out_by_prefix(blobs):
    data = b"some scan bytes"
    key = blobs.put(data)
    assert key == hashlib.sha256(data).hexdigest()
    assert blobs.path(key) == blobs.root / key[:2] / key[2:]
    assert blobs.path(key).read_bytes() == data
    assert blobs.exists(key)
    assert blobs.get(key) == data


def test_put_is_idempotent(blobs):
    first = blobs.put(b"same")
    modified = blobs.path(first).stat().st_mtime_ns
    assert blobs.put(b"same") == first
    assert blobs.path(first).stat().st_mtime_ns == modified
    assert [p for p in blobs.root.rglob("*") if p.is_file()] == [blobs.path(first)]


def test_a_failed_write_leaves_neither_blob_nor_temp_file(blobs, monkeypatch):
    def failing_fsync(_fd):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="disk full"):
        blobs.put(b"never stored")
    assert [p for p in blobs.root.rglob("*") if p.is_file()] == []


def test_corruption_is_detected_on_read(blobs):
    key = blobs.put(b"original")
    blobs.path(key).write_bytes(b"tampered")
    with pytest.raises(BlobCorruptedError):
        blobs.get(key)


def test_put_repairs_a_corrupted_blob(blobs):
    key = blobs.put(b"original")
    blobs.path(key).write_bytes(b"tampered")
    assert blobs.put(b"original") == key
    assert blobs.get(key) == b"original"


def test_missing_blob(blobs):
    key = hashlib.sha256(b"absent").hexdigest()
    assert not blobs.exists(key)
    with pytest.raises(BlobNotFoundError):
        blobs.get(key)


@pytest.mark.parametrize("key", ["../../etc/passwd", "ab", "A" * 64, "g" * 64, ""])
def test_keys_that_are_not_sha256_hex_are_refused(blobs, key):
    with pytest.raises(ValueError, match="not a blob key"):
        blobs.path(key)


def test_check_writable(blobs, tmp_path):
    blobs.check_writable()
    assert list(blobs.root.iterdir()) == []
    with pytest.raises(OSError):
        BlobStore(tmp_path / "missing").check_writable()
