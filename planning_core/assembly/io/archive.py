"""Safe extraction of a ZIP of per-part mesh files.

The archive directory is checked before anything is written (member count, declared
uncompressed total, compression ratios, absolute / escaping paths, symlinks); while
extracting, bytes are counted as they stream so a lying directory cannot exceed the
limits either.
"""

from __future__ import annotations

import logging
import shutil
import stat
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path, PurePosixPath

from planning_core.assembly.io.meshfile import PART_MESH_SUFFIXES
from planning_core.assembly.limits import ImportLimits
from planning_core.errors import InputError

log = logging.getLogger(__name__)

_CHUNK = 1 << 20


def _too_large(zip_name: str, message: str, **details: object) -> InputError:
    return InputError(message, code="zip-too-large", file=zip_name, details=dict(details))


def _unsafe(zip_name: str, member: str, why: str) -> InputError:
    return InputError(
        f"ZIP member {member!r} {why}; archives must only hold plain files below their root.",
        code="zip-unsafe-path",
        file=zip_name,
        details={"member": member},
    )


def _member_path(zip_name: str, info: zipfile.ZipInfo) -> PurePosixPath | None:
    """Validated relative path of a member, None for directories and OS junk."""
    raw = info.filename
    if "\\" in raw:
        raw = raw.replace("\\", "/")
    if raw.startswith("/") or (len(raw) > 1 and raw[1] == ":"):
        raise _unsafe(zip_name, info.filename, "has an absolute path")
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        raise _unsafe(zip_name, info.filename, "is a symbolic link")
    parts = [p for p in PurePosixPath(raw).parts if p not in ("", ".")]
    if ".." in parts:
        raise _unsafe(zip_name, info.filename, "escapes the archive root with '..'")
    if info.is_dir() or not parts:
        return None
    if parts[0] == "__MACOSX" or parts[-1].startswith("."):
        return None
    if "\x00" in info.orig_filename:  # zipfile cuts the name at the NUL: not the user's name
        return None
    return PurePosixPath(*parts)


def check_zip_directory(
    zf: zipfile.ZipFile, zip_name: str, limits: ImportLimits
) -> list[tuple[zipfile.ZipInfo, PurePosixPath]]:
    """Validate the archive directory against ``limits``; returns the members to extract."""
    infos = zf.infolist()
    if len(infos) > limits.max_zip_members:
        raise _too_large(
            zip_name,
            f"{zip_name} has {len(infos)} members, more than the limit of {limits.max_zip_members}.",
            members=len(infos),
            limit=limits.max_zip_members,
        )
    members: list[tuple[zipfile.ZipInfo, PurePosixPath]] = []
    total = 0
    compressed = 0
    for info in infos:
        rel = _member_path(zip_name, info)
        if rel is None:
            continue
        total += info.file_size
        compressed += info.compress_size
        ratio = info.file_size / max(info.compress_size, 1)
        if info.file_size > 0 and ratio > limits.max_zip_ratio:
            raise _too_large(
                zip_name,
                f"ZIP member {info.filename!r} expands {ratio:.0f}x, more than the limit of "
                f"{limits.max_zip_ratio:g}x (possible zip bomb).",
                member=info.filename,
                ratio=ratio,
            )
        if info.file_size > limits.max_file_bytes:
            raise InputError(
                f"ZIP member {info.filename!r} is {info.file_size} bytes, more than the limit of "
                f"{limits.max_file_bytes} bytes.",
                code="file-too-large",
                file=info.filename,
            )
        members.append((info, rel))
    if total > limits.max_zip_uncompressed_bytes:
        raise _too_large(
            zip_name,
            f"{zip_name} expands to {total} bytes, more than the limit of "
            f"{limits.max_zip_uncompressed_bytes}.",
            uncompressed=total,
            limit=limits.max_zip_uncompressed_bytes,
        )
    if total > 0 and total / max(compressed, 1) > limits.max_zip_ratio:
        raise _too_large(
            zip_name,
            f"{zip_name} expands {total / max(compressed, 1):.0f}x overall, more than the limit of "
            f"{limits.max_zip_ratio:g}x (possible zip bomb).",
        )
    return members


def _find_root(root: Path, notes: list[str] | None = None) -> Path:
    """Descend through wrapper folders (a ZIP of one folder) to the folder with the parts.

    A folder is a wrapper when it holds no part file and exactly one (non-hidden)
    sub-folder; the files beside that sub-folder are not read and are noted.
    """
    current = root
    outside: list[str] = []
    while True:
        entries = [p for p in current.iterdir() if not p.name.startswith(".")]
        has_parts = any(p.is_file() and p.suffix.lower() in PART_MESH_SUFFIXES for p in entries)
        dirs = [p for p in entries if p.is_dir()]
        if has_parts or len(dirs) != 1:
            break
        outside.extend(p.relative_to(root).as_posix() for p in sorted(current.iterdir()) if p != dirs[0])
        current = dirs[0]
    if notes is not None and outside:
        where = current.relative_to(root).as_posix()
        notes.extend(
            f"skipped {rel!r}: outside the folder the parts are read from ({where!r})" for rel in outside
        )
    return current


def _skipped_members(zf: zipfile.ZipFile, members: list[tuple[zipfile.ZipInfo, PurePosixPath]]) -> list[str]:
    """Notes for the file members :func:`check_zip_directory` left out (directories are not files)."""
    kept = {id(info) for info, _ in members}
    out: list[str] = []
    mac = 0
    for info in zf.infolist():
        if info.is_dir() or id(info) in kept:
            continue
        if info.filename.replace("\\", "/").split("/")[0] == "__MACOSX":
            mac += 1
        elif "\x00" in info.orig_filename:
            shown = info.orig_filename.replace("\x00", "\\0")
            out.append(f"skipped '{shown}': a NUL character in the member name (not a valid file name)")
        else:
            out.append(f"skipped hidden file {info.filename!r}")
    if mac:
        out.append(f"skipped {mac} macOS metadata members (__MACOSX/)")
    return out


@contextmanager
def extracted_zip(path: Path, limits: ImportLimits, notes: list[str] | None = None) -> Iterator[Path]:
    """Extract ``path`` into a temporary folder (removed on exit) and yield the part folder.

    Members that are not extracted (hidden files, ``__MACOSX`` resource forks) and the
    files beside a wrapper folder are reported in ``notes`` when it is given.
    """
    limits.check_file_size(path)
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise InputError(f"Could not read {path.name}: {exc}", code="corrupt-file", file=path.name) from exc
    tmp = Path(tempfile.mkdtemp(prefix="disasm-zip-"))
    try:
        with zf:
            members = check_zip_directory(zf, path.name, limits)
            if notes is not None:
                notes.extend(_skipped_members(zf, members))
            written = 0
            for info, rel in members:
                target = tmp.joinpath(*rel.parts)
                # Belt and braces: the resolved target must stay below the temp root.
                if not target.resolve().is_relative_to(tmp.resolve()):
                    raise _unsafe(path.name, info.filename, "escapes the archive root")
                target.parent.mkdir(parents=True, exist_ok=True)
                member_bytes = 0
                try:
                    with zf.open(info) as src, open(target, "wb") as dst:
                        while chunk := src.read(_CHUNK):
                            member_bytes += len(chunk)
                            written += len(chunk)
                            if member_bytes > info.file_size or written > limits.max_zip_uncompressed_bytes:
                                raise _too_large(
                                    path.name,
                                    f"ZIP member {info.filename!r} expands beyond its declared size or the "
                                    f"archive limit of {limits.max_zip_uncompressed_bytes} bytes.",
                                    member=info.filename,
                                )
                            dst.write(chunk)
                except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
                    raise InputError(
                        f"Could not extract {info.filename!r} from {path.name}: {exc}",
                        code="corrupt-file",
                        file=path.name,
                    ) from exc
            log.info("extracted %d members (%d bytes) of %s", len(members), written, path.name)
            yield _find_root(tmp, notes)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
