"""Sample products the project generates itself (the real third-party CAD is for tests only).

* :func:`fig3_example` - the paper's Fig. 3 seven-part example (P1..P7).
* :func:`generate_product` - a procedural electro-mechanical product of ``n_parts``
  parts; :func:`condenser_unit` (74) and :func:`television` (133) stand in for the
  paper's Objects A and B.
* :func:`build_product` / :func:`fig3_product` - the same with the generator's ground
  truth (:class:`GeneratedProduct`: per-part proxies, fastener hosts, a removal plan).
* :func:`export_assembly` / :func:`export_zip` - one binary STL per part + ``manifest.json``.
* :data:`SAMPLES` - the catalogue by name.

All geometry is in metres, assembly frame +z up, in its assembled state.
"""

from planning_core.samples.builder import GeneratedProduct
from planning_core.samples.catalog import SAMPLES
from planning_core.samples.enclosure import build_product, condenser_unit, generate_product, television
from planning_core.samples.export import assembly_manifest, export_assembly, export_zip
from planning_core.samples.fig3 import fig3_example, fig3_product

__all__ = [
    "SAMPLES",
    "GeneratedProduct",
    "assembly_manifest",
    "build_product",
    "condenser_unit",
    "export_assembly",
    "export_zip",
    "fig3_example",
    "fig3_product",
    "generate_product",
    "television",
]
