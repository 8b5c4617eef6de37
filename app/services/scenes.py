"""The glTF exports behind the routes: run the builders in the import pool, cache the bytes.

A model or an animation is a pure function of its inputs (the stored file, manifest and
overrides; the plan and the cell), so its ETag is a digest of them and the last few exports are
kept in memory: the UI asks for a model again on every visit, and re-reading a CAD file costs
seconds.
"""

from __future__ import annotations

import hashlib
import json
import logging
import threading
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from app.context import ServiceContext
from app.db.models import AssemblyRow
from app.problems import ProblemError, ProblemItem

log = logging.getLogger(__name__)
GLB = "model/gltf-binary"
EXPORT_VERSION = "4"  # bump when the exported scene changes: ETags then change too
CACHE_BYTES = 64 * 2**20

_cache: OrderedDict[str, bytes] = OrderedDict()
_cache_lock = threading.Lock()


def digest(*parts: Any) -> str:
    raw = json.dumps([EXPORT_VERSION, *parts], sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(raw.encode()).hexdigest()


def model_digest(row: AssemblyRow) -> str:
    return digest("model", row.file_sha256, row.manifest, row.overrides or {})


def animation_digest(row: AssemblyRow, plan_sha256: str, cell_config: dict[str, Any]) -> str:
    return digest("animation", row.file_sha256, row.manifest, row.overrides or {}, plan_sha256, cell_config)


def _cached(key: str) -> bytes | None:
    with _cache_lock:
        data = _cache.get(key)
        if data is not None:
            _cache.move_to_end(key)
        return data


def _remember(key: str, data: bytes) -> None:
    with _cache_lock:
        _cache[key] = data
        while _cache and sum(len(v) for v in _cache.values()) > CACHE_BYTES:
            _cache.popitem(last=False)


def export(
    ctx: ServiceContext,
    key: str,
    row: AssemblyRow,
    fn: Callable[..., dict[str, Any]],
    *extra: Any,
) -> bytes:
    """``fn(blob, file_name, manifest, overrides, limits, *extra)`` in the import pool: the GLB
    bytes, or a 422 problem naming what could not be exported (never a 500)."""
    hit = _cached(key)
    if hit is not None:
        return hit
    st = ctx.settings
    limits = (st.max_parts, st.max_faces, st.max_upload_bytes)
    blob = str(ctx.store.path(row.file_sha256))
    lane = "small" if Path(blob).stat().st_size <= st.import_small_bytes else "large"
    try:
        future = ctx.import_pool(lane).submit(
            fn, blob, row.file_name, row.manifest, row.overrides or {}, limits, *extra
        )
        result = future.result(timeout=st.import_timeout_s)
    except FutureTimeout:
        ctx.reset_import_pool(lane, kill=True)
        raise ProblemError(
            422, "export-timeout", f"Exporting {row.file_name} took longer than {st.import_timeout_s:.0f} s."
        ) from None
    except BrokenProcessPool:
        ctx.reset_import_pool(lane)
        raise ProblemError(
            422, "unreadable-file", f"{row.file_name} could not be read for the export."
        ) from None
    if "error" in result:
        err = result["error"]
        raise ProblemError(
            422,
            err.get("code", "export-failed"),
            err.get("message", "the export failed"),
            [
                ProblemItem(
                    part=err.get("part"),
                    file=err.get("file"),
                    code=err.get("code", "export-failed"),
                    message=err.get("message", ""),
                )
            ],
        )
    data: bytes = result["glb"]
    _remember(key, data)
    log.info("exported %s (%d bytes) of %s", fn.__name__, len(data), row.id)
    return data
