"""Content-addressed blob store on the local disk.

A blob's key is the SHA-256 of its bytes in lowercase hex; it lives at
``<root>/<key[:2]>/<key[2:]>``. Writes are atomic (temp file + fsync + rename), so a
reader sees a whole blob or none, and every read re-hashes the bytes, so a blob damaged
on disk raises :class:`BlobCorruptedError` instead of being served.
"""

from __future__ import annotations

import hashlib
import re
import tempfile
from pathlib import Path

from models.atomic_write import write_bytes_atomic

_KEY_PATTERN = re.compile(r"[0-9a-f]{64}")


class BlobNotFoundError(LookupError):
    """No blob is stored under the key."""


class BlobCorruptedError(RuntimeError):
    """The stored bytes no longer hash to their key."""


def blob_key(data: bytes) -> str:
    """The key of ``data``: its SHA-256 digest, 64 lowercase hex characters."""
    return hashlib.sha256(data).hexdigest()


class BlobStore:
    """Blobs under ``root`` (a folder, created by :meth:`ensure_root`)."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def ensure_root(self) -> None:
        """Create the root folder if it is missing."""
        self.root.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        """Where the blob ``key`` lives. Reading the file directly skips verification.

        Raises ``ValueError`` unless ``key`` is 64 lowercase hex characters, so a key
        can never address a file outside the store.
        """
        if not _KEY_PATTERN.fullmatch(key):
            raise ValueError(f"not a blob key (64 lowercase hex characters): {key!r}")
        return self.root / key[:2] / key[2:]

    def exists(self, key: str) -> bool:
        return self.path(key).is_file()

    def put(self, data: bytes) -> str:
        """Store ``data`` and return its key. Idempotent and atomic.

        A blob already stored intact is left alone; a damaged one is replaced.
        """
        key = blob_key(data)
        path = self.path(key)
        if not (path.is_file() and self._file_digest(path) == key):
            write_bytes_atomic(path, data)
        return key

    def get(self, key: str) -> bytes:
        """The bytes stored under ``key``, verified against the key."""
        path = self.path(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError as exc:
            raise BlobNotFoundError(key) from exc
        if blob_key(data) != key:
            raise BlobCorruptedError(f"blob {key} does not match its SHA-256")
        return data

    def check_writable(self) -> None:
        """Raise ``OSError`` unless a file can be created in the root folder."""
        with tempfile.NamedTemporaryFile(dir=self.root, prefix=".probe-"):
            pass

    @staticmethod
    def _file_digest(path: Path) -> str:
        with path.open("rb") as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()
