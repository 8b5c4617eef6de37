"""Shared fixtures. The real CAD assemblies the tests use are bundled in ``examples/assemblies``
(with their licences and provenance): a clone needs nothing beside it."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
REAL_ASSEMBLIES = REPO_ROOT / "examples" / "assemblies"


@pytest.fixture(scope="session")
def real_assemblies() -> Path:
    """Path of the bundled real assemblies; a missing folder is an error, never a skip."""
    if not REAL_ASSEMBLIES.is_dir():
        raise RuntimeError(f"bundled real assemblies not found at {REAL_ASSEMBLIES}")
    return REAL_ASSEMBLIES
