"""The Docker image's warm-up (``disasm sequence sample:fig3``) compiles every numba kernel a
plan uses: a larger product planned afterwards with the same cache compiles nothing more."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _sequence(sample: str, cache: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run(
        [sys.executable, "-m", "disasm_cli.main", "sequence", sample, "--seed", "0"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]


def test_fig3_warm_up_compiles_every_kernel_the_condenser_needs(tmp_path: Path) -> None:
    _sequence("sample:fig3", tmp_path)
    compiled = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    assert any(name.endswith(".nbi") for name in compiled)  # the warm-up did write the cache
    _sequence("sample:condenser", tmp_path)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == compiled
