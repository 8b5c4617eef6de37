"""Shared fixtures. The real CAD assemblies live in ``../shared/assemblies`` beside the checkout."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_ASSEMBLIES = (REPO_ROOT / ".." / "shared" / "assemblies").resolve()


@pytest.fixture(scope="session")
def shared_assemblies() -> Path:
    """Path of the shared real assemblies; a missing folder is an error, never a skip."""
    if not SHARED_ASSEMBLIES.is_dir():
        raise RuntimeError(f"shared assemblies not found at {SHARED_ASSEMBLIES}")
    return SHARED_ASSEMBLIES
