"""The paper's Fig. 3 seven-part example (P1..P7), built as honest geometry.

Paper: P1-P4 are screws; P5 and P7 have through-holes; P6 has threaded holes and is
the base; P5 and P7 are fixed to P6 via {P3, P4} and {P1, P2}. Contacts P6-P5 and
P6-P7; connections P1-P7, P1-P6, P2-P7, P2-P6, P3-P5, P3-P6, P4-P5, P4-P6;
constraints P5->P1, P5->P2, P5->P7.

Geometry (millimetres here, metres in the returned meshes; assembly frame +z up)::

    P6  base block     x 0..100, y 0..60, z 0..30, with a pocket x 10..50, y 10..50, z 18..30
    P7  plate          x 11..49, y 11..49, z 18..23 (in the pocket: rests on its floor,
                       1 mm clearance to the four pocket walls)
    P1  M3x10 screw    axis +z at (20, 30): head z 23..26 on P7, shank z 13..23 (through P7,
    P2  M3x10 screw    axis +z at (40, 30):            5 mm into P6 below the pocket floor)
    P5  cover plate    x 5..95, y 5..55, z 30..36: lies on P6's top face and overhangs the
                       whole pocket, 7 mm above P7 and 4 mm above the heads of P1, P2
    P3  M3x10 screw    axis +z at (75, 18): head z 36..39 on P5, shank z 26..36
    P4  M3x10 screw    axis +z at (75, 42):            (through P5, 4 mm into P6)

Holes are not modelled: shanks overlap the parts they pass through or thread into
(as in most CAD exports). What this gives a structural analysis:

* contacts (touching faces, no gap): P5-P6 (z = 30 plane), P7-P6 (pocket floor z = 18);
  P5 touches neither P7 nor P1/P2 (gaps of 7 and 4 mm), P3/P4 are 25 mm from the pocket;
* connections: each screw's shank overlaps exactly the plate it passes and P6, and its
  head underside touches that plate;
* blocking: P1, P2 sit below the pocket rim, so their heads are boxed in sideways by P6
  and from above by P5: their only non-base blocker is P5 (+z). P7 is boxed in by the
  pocket walls and floor (the base) and from above by P5 and its own screw heads, so
  apart from the base its blockers are all along +z. P5 itself is free of every part
  but its own screws P3, P4.
"""

from __future__ import annotations

import numpy as np

from planning_core.assembly.model import Assembly, PartKind, Tool
from planning_core.samples.builder import GeneratedProduct, ProductBuilder
from planning_core.samples.parts import MM, box_mesh, box_minus_boxes, cap_screw
from planning_core.samples.verify import plan_rounds


def fig3_product() -> GeneratedProduct:
    """The Fig. 3 example with the generator's ground truth (see module docstring)."""
    b = ProductBuilder()
    mm = np.asarray
    order = ["P1", "P2", "P3", "P4", "P5", "P6", "P7"]
    index = {name: k for k, name in enumerate(order)}  # paper order: "Pk" has index k-1

    p6_mesh = box_minus_boxes(
        (mm([0, 0, 0]) * MM, mm([100, 60, 30]) * MM), [(mm([10, 10, 18]) * MM, mm([50, 50, 31]) * MM)]
    )
    p6_proxies = [  # floor below the pocket and the four walls around it
        (mm([0, 0, 0]) * MM, mm([100, 60, 18]) * MM),
        (mm([0, 0, 18]) * MM, mm([10, 60, 30]) * MM),
        (mm([50, 0, 18]) * MM, mm([100, 60, 30]) * MM),
        (mm([10, 0, 18]) * MM, mm([50, 10, 30]) * MM),
        (mm([10, 50, 18]) * MM, mm([50, 60, 30]) * MM),
    ]
    screw_specs = {  # name -> (seat of the head in mm, plate it holds)
        "P1": ((20.0, 30.0, 23.0), "P7"),
        "P2": ((40.0, 30.0, 23.0), "P7"),
        "P3": ((75.0, 18.0, 36.0), "P5"),
        "P4": ((75.0, 42.0, 36.0), "P5"),
    }
    for name in order:
        if name in screw_specs:
            seat, _ = screw_specs[name]
            b.add_fastener(cap_screw("M3", 10, "+z", mm(seat) * MM), module="fig3", hosts=[], name=name)
        elif name == "P5":
            mesh = box_mesh(mm([5, 5, 30]) * MM, mm([95, 55, 36]) * MM)
            b.add(name, mesh, PartKind.REGULAR, Tool.SUCTION, module="fig3")
        elif name == "P6":
            b.add(name, p6_mesh, PartKind.REGULAR, Tool.GRIPPER, module="fig3", proxies=p6_proxies)
        else:
            mesh = box_mesh(mm([11, 11, 18]) * MM, mm([49, 49, 23]) * MM)
            b.add(name, mesh, PartKind.REGULAR, Tool.SUCTION, module="fig3")
    # Hosts are linked once every part exists (a screw precedes its plate in paper order).
    for name, (_, plate) in screw_specs.items():
        b.link(index[name], [index[plate], index["P6"]])
    product = b.build(
        "fig3_example",
        base=index["P6"],
        targets=[],
        notes=["The paper's Fig. 3 example (P1-P4 screws, P6 base); see planning_core.samples.fig3."],
    )
    product.set_plan(plan_rounds(product))
    return product


def fig3_example() -> Assembly:
    """The paper's Fig. 3 seven-part example: parts named exactly ``"P1"`` .. ``"P7"``
    (indices 0..6), base P6, metres, +z up. Geometry: :mod:`planning_core.samples.fig3`."""
    return fig3_product().assembly
