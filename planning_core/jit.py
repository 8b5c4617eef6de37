"""numba, imported once for the compiled kernels, and their decorator.

``jit``: ``nopython`` with ``cache=True`` (machine code stored in the module's ``__pycache__``
and loaded by later processes; where that directory is read-only numba uses the user's
cache directory or ``NUMBA_CACHE_DIR``, and where none is writable :func:`jit` compiles
in memory) and ``nogil``. No fastmath: the
kernels reproduce the reference's floating-point results bit for bit.

numba probes for the ``coverage`` package when it is imported and expects the real one.
Running a script in ``bench/`` puts that directory first on ``sys.path``, where
``bench/coverage.py`` (a benchmark, not the package) would be found instead and numba's
import would fail; the probe is then told there is no coverage package.
"""

from __future__ import annotations

import importlib.util
import logging
import sys
from collections.abc import Callable
from typing import Any


def _import_numba() -> Any:
    spec = importlib.util.find_spec("coverage") if "coverage" not in sys.modules else None
    shadowed = spec is not None and spec.submodule_search_locations is None  # a lone coverage.py
    if shadowed:
        sys.modules["coverage"] = None  # type: ignore[assignment]  # makes the probe's import fail
    try:
        import numba
        import numba.extending
    finally:
        if shadowed:
            del sys.modules["coverage"]
    return numba


numba = _import_numba()
log = logging.getLogger(__name__)
_warned: list[bool] = []


def jit(fn: Callable[..., Any]) -> Any:
    """``numba.njit(cache=True, nogil=True)``, or without the cache where numba finds no
    writable place for it (a read-only install and no writable home or ``NUMBA_CACHE_DIR``:
    numba then refuses the function outright; compiling per process is slower to start but
    gives the same results)."""
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError as exc:  # "cannot cache function ...: no locator available"
        if not _warned:
            _warned.append(True)
            log.warning("numba cannot cache the compiled kernels (%s); compiling them in memory", exc)
        return numba.njit(nogil=True)(fn)


def trailing_zeros(x: Any) -> int:
    """Index of the lowest set bit of a non-zero uint64 word. Compiled code uses LLVM's cttz
    (the overload below); this body runs under ``NUMBA_DISABLE_JIT=1`` (debugging)."""
    v = int(x)
    return (v & -v).bit_length() - 1


@numba.extending.overload(trailing_zeros)
def _trailing_zeros_impl(x):  # type: ignore[no-untyped-def]  # numba matches the signatures by name
    from numba.cpython.unsafe.numbers import trailing_zeros as cttz

    def impl(x):  # type: ignore[no-untyped-def]
        return cttz(x)  # type: ignore[call-arg]  # an intrinsic: numba supplies the context

    return impl
