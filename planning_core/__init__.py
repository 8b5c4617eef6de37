"""disasm planning core: sequence, task, motion and schedule planning for disassembly cells.

Pure library: no web, queue or database code lives here. Conventions used throughout:

* lengths in metres, time in seconds, angles in radians;
* every geometric quantity is expressed in the *assembly frame*: the product's CAD
  frame after import normalisation, with +z up (gravity along -z);
* removal orders are stored *first removed first* (the paper's ``O`` is the reverse;
  convert only at the boundary).
"""

__version__ = "0.1.0"
