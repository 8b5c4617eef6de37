"""Import timings of the bundled real assemblies (python bench/import_assemblies.py).

Prints, per assembly: parts, triangles, fasteners, base, wall time of load_assembly
(median of --repeat runs) and the time label inference alone takes on the loaded parts.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from planning_core.assembly import infer_labels, load_assembly

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"
CR10: dict[str, object] = {"units": "mm", "up_axis": "-y"}
IKEA: dict[str, object] = {"units": "m", "up_axis": "+y"}


def cases() -> list[tuple[str, Path, dict[str, object] | None]]:
    cfg = json.loads((SHARED / "asap_beam" / "config.json").read_text())
    out: list[tuple[str, Path, dict[str, object] | None]] = [
        ("step_as1", SHARED / "step_as1" / "as1-oc-214.stp", None),
        ("cr10/Y_limit_components", SHARED / "cr10" / "Y_limit_components", CR10),
        ("cr10/Sprinkler_assembly", SHARED / "cr10" / "Sprinkler_assembly", CR10),
        ("cr10/Controller_Box", SHARED / "cr10" / "Controller_Box", CR10),
        (
            "asap_beam",
            SHARED / "asap_beam",
            {"units": "cm", "placements": {k: v["final_state"] for k, v in cfg.items()}},
        ),
    ]
    for folder in sorted(p for p in (SHARED / "ikea").glob("*/*") if p.is_dir()):
        out.append((f"ikea/{folder.parent.name}/{folder.name}", folder, IKEA))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    header = f"{'assembly':32s} {'parts':>5s} {'faces':>8s} {'fast.':>5s} {'base':24s}"
    print(f"{header} {'load s':>7s} {'labels s':>8s}")
    for name, path, manifest in cases():
        times, label_times = [], []
        for _ in range(args.repeat):
            t = time.perf_counter()
            asm = load_assembly(path, manifest)
            times.append(time.perf_counter() - t)
            # Label inference alone, on fresh copies (no cached hulls), for its share.
            meshes = [p.mesh.copy() for p in asm.parts]
            t = time.perf_counter()
            infer_labels(asm.names, meshes)
            label_times.append(time.perf_counter() - t)
        faces = sum(len(p.mesh.faces) for p in asm.parts)
        fasteners = sum(p.is_fastener for p in asm.parts)
        print(
            f"{name:32s} {len(asm):5d} {faces:8d} {fasteners:5d} {asm.names[asm.base][:24]:24s} "
            f"{statistics.median(times):7.2f} {statistics.median(label_times):8.2f}"
        )


if __name__ == "__main__":
    main()
