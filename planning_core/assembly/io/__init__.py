"""CAD import: readers per format, dispatch, manifest files and the load pipeline."""

from planning_core.assembly.io.dispatch import SUPPORTED, read_raw
from planning_core.assembly.io.load import load_assembly
from planning_core.assembly.io.manifest_file import MANIFEST_FILENAME, load_manifest
from planning_core.assembly.io.raw import RawAssembly, RawPart

__all__ = [
    "MANIFEST_FILENAME",
    "SUPPORTED",
    "RawAssembly",
    "RawPart",
    "load_assembly",
    "load_manifest",
    "read_raw",
]
