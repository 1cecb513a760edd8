"""VTK output for ParaView: grains as points with their radius, bonds as lines, as VTK XML
PolyData (``.vtp``, ASCII), and a ``.pvd`` collection of the series that ParaView opens in one
go (File > Open NAME.pvd: one time step per snapshot, the time being the debonding factor xi).
"""
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from demcore.engine.state import INTACT


def _array(name, values, components=1):
    text = " ".join(f"{v:.9e}" for v in np.ravel(values))
    return (f'<DataArray type="Float64" Name="{name}" NumberOfComponents="{components}" '
            f'format="ascii">{text}</DataArray>')


def write_vtk(path, sim) -> Path:
    """Write one VTK XML PolyData file: points = grain centres [m] with ``radius`` [m] and
    ``velocity`` [m/s]; lines = intact bonds with ``bond_area`` [m^2]. Returns the path."""
    path = Path(path)
    g, b = sim.grains, sim.bonds
    intact = np.flatnonzero(b.mode == INTACT)
    conn = " ".join(f"{b.i[k]} {b.j[k]}" for k in intact)
    offsets = " ".join(str(2 * (n + 1)) for n in range(len(intact)))
    xml = f"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">
<PolyData><Piece NumberOfPoints="{g.n}" NumberOfVerts="0" NumberOfLines="{len(intact)}" NumberOfStrips="0" NumberOfPolys="0">
<Points>{_array("position", g.pos, 3)}</Points>
<PointData Scalars="radius">{_array("radius", g.radius)}{_array("velocity", g.vel, 3)}</PointData>
<Lines><DataArray type="Int64" Name="connectivity" format="ascii">{conn}</DataArray><DataArray type="Int64" Name="offsets" format="ascii">{offsets}</DataArray></Lines>
<CellData Scalars="bond_area">{_array("bond_area", b.area[intact])}</CellData>
</Piece></PolyData>
</VTKFile>
"""
    path.write_text(xml)
    return path


def write_collection(path, entries) -> Path:
    """Write the ``.pvd`` collection ``path`` of ``entries``: (time, file) pairs, the files
    given relative to the collection's folder. Returns the path."""
    path = Path(path)
    rows = "\n".join(f'<DataSet timestep="{t:.9g}" part="0" file={quoteattr(str(f))}/>'
                     for t, f in entries)
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                    f"<Collection>\n{rows}\n</Collection>\n</VTKFile>\n")
    return path
