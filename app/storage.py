"""Content-addressed file store on disk: ``<root>/<sha[:2]>/<sha256>``.

Uploads are *staged* (:meth:`FileStore.stage_fileobj`): streamed to a temporary file while
hashing, with a hard size cap. An upload enters the store only when it validated and
:meth:`FileStore.commit` moves it into place atomically (the same content is stored once;
files are read-only once stored), so a rejected upload leaves nothing behind
(:meth:`FileStore.discard`).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from typing import BinaryIO

CHUNK = 1024 * 1024


class TooLarge(Exception):
    """The stream exceeded the size cap (the partial file has been removed)."""

    def __init__(self, limit: int) -> None:
        super().__init__(f"more than {limit} bytes")
        self.limit = limit


class Staged:
    """An upload streamed to the store's temporary folder, not yet in the store."""

    def __init__(self, path: Path, sha256: str, size: int) -> None:
        self.path, self.sha256, self.size = path, sha256, size


class FileStore:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self._tmp = self.root / "tmp"

    def path(self, sha256: str) -> Path:
        if len(sha256) != 64 or any(c not in "0123456789abcdef" for c in sha256):
            raise ValueError(f"not a sha256 digest: {sha256!r}")
        return self.root / sha256[:2] / sha256

    def exists(self, sha256: str) -> bool:
        return self.path(sha256).is_file()

    def stage_fileobj(self, src: BinaryIO, max_bytes: int) -> Staged:
        """Copy ``src`` into a temporary file of the store (hashing, capped); not committed.
        Raises :class:`TooLarge` (the partial file is removed)."""
        self._tmp.mkdir(parents=True, exist_ok=True)
        digest = hashlib.sha256()
        size = 0
        fd, tmp_name = tempfile.mkstemp(dir=self._tmp, prefix="staged-")
        try:
            with os.fdopen(fd, "wb") as fh:
                while chunk := src.read(CHUNK):
                    size += len(chunk)
                    if size > max_bytes:
                        raise TooLarge(max_bytes)
                    digest.update(chunk)
                    fh.write(chunk)
        except BaseException:
            Path(tmp_name).unlink(missing_ok=True)
            raise
        return Staged(Path(tmp_name), digest.hexdigest(), size)

    def commit(self, staged: Staged) -> str:
        """Move a validated upload into the store (dedup by content); returns its sha256."""
        return self._commit(staged.path, staged.sha256)

    @staticmethod
    def discard(staged: Staged) -> None:
        """Drop a rejected upload."""
        staged.path.unlink(missing_ok=True)

    def usage_bytes(self) -> int:
        """Bytes of every file under the store's root (blobs and temporary files)."""
        return sum(p.stat().st_size for p in self.root.rglob("*") if p.is_file())

    def save_bytes(self, data: bytes) -> str:
        """Store ``data`` (small documents); returns its sha256."""
        self._tmp.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=self._tmp, prefix="bytes-")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        return self._commit(Path(tmp_name), hashlib.sha256(data).hexdigest())

    def _commit(self, tmp: Path, sha256: str) -> str:
        target = self.path(sha256)
        if target.is_file():
            tmp.unlink(missing_ok=True)  # already stored: content addressing dedups
            return sha256
        target.parent.mkdir(parents=True, exist_ok=True)
        os.chmod(tmp, 0o444)
        os.replace(tmp, target)
        return sha256

    def materialise(self, sha256: str, file_name: str, directory: Path) -> Path:
        """Make the blob visible under its original ``file_name`` in ``directory`` (importers
        choose the format by extension). Uses a symlink; the blob itself is never modified."""
        safe = Path(file_name).name or "upload.bin"
        link = Path(directory) / safe
        link.symlink_to(self.path(sha256))
        return link
