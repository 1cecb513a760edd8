"""VTK output for ParaView: grains as points with their radius, bonds as lines (legacy ASCII)."""
from pathlib import Path

import numpy as np

from .state import INTACT


def write_vtk(path, sim) -> Path:
    """Write one legacy-VTK polydata file: points = grain centres [m] with ``radius`` [m] and
    ``velocity`` [m/s]; lines = intact bonds with ``bond_area`` [m^2]. Returns the path."""
    path = Path(path)
    g, b = sim.grains, sim.bonds
    intact = np.flatnonzero(b.mode == INTACT)
    lines = ["# vtk DataFile Version 3.0", "debond sample", "ASCII", "DATASET POLYDATA",
             f"POINTS {g.n} double"]
    lines += [f"{x:.9e} {y:.9e} {z:.9e}" for x, y, z in g.pos]
    lines.append(f"LINES {len(intact)} {3 * len(intact)}")
    lines += [f"2 {b.i[k]} {b.j[k]}" for k in intact]
    lines += [f"POINT_DATA {g.n}", "SCALARS radius double 1", "LOOKUP_TABLE default"]
    lines += [f"{r:.9e}" for r in g.radius]
    lines.append("VECTORS velocity double")
    lines += [f"{x:.9e} {y:.9e} {z:.9e}" for x, y, z in g.vel]
    lines += [f"CELL_DATA {len(intact)}", "SCALARS bond_area double 1", "LOOKUP_TABLE default"]
    lines += [f"{a:.9e}" for a in b.area[intact]]
    path.write_text("\n".join(lines) + "\n")
    return path
