"""Catalogue of the shipped sample products, by name."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from planning_core.assembly.model import Assembly
from planning_core.samples.enclosure import condenser_unit, generate_product, television
from planning_core.samples.fig3 import fig3_example

SAMPLES: dict[str, Callable[[], Assembly]] = {
    "fig3": fig3_example,
    "condenser": condenser_unit,  # 74 parts, target the motor (paper Object A)
    "television": television,  # 133 parts, target the controller board (paper Object B)
    "enclosure-300": partial(generate_product, 300),
}
"""Zero-argument factories (seed 0) of the sample products."""
