"""State of the scene as explicit structs of arrays, docs/model.md §2-§3.

Every field is a NumPy array (or a scalar) with its shape, dtype and SI unit given below.
Kernels receive a table's :meth:`Table.view`, a NamedTuple of its arrays made from the
dataclass's fields (``Grains.View``, ...), so a new field is declared once, here, and a kernel
reads it as ``p.kn[k]``; only the kernels of the module that owns a table write into it
(contact.py the contact tables, motion.py the grains, walls.py the walls).

Walls are the six faces of an axis-aligned box, in YADE's ``aabbWalls`` order
``minX, maxX, minY, maxY, minZ, maxZ`` (index ``w``, axis ``w // 2``, outward normal sign
``-1`` for even and ``+1`` for odd ``w``).
"""
from __future__ import annotations

import collections
import dataclasses
import typing
from dataclasses import dataclass

import numpy as np

WALL_NAMES = ("minX", "maxX", "minY", "maxY", "minZ", "maxZ")
N_WALLS = 6
TOP, LATERAL = WALL_NAMES.index("maxZ"), WALL_NAMES.index("maxX")
"""The oedometer's moving walls: the top wall (servo to P) and the lateral wall (step h)."""

# bond break modes, docs/model.md §3 (recorded per bond with the step)
INTACT, BROKEN_TENSION, BROKEN_SHEAR, BROKEN_CHEMICAL = 0, 1, 2, 3


class Table:
    """A struct of arrays; :meth:`view` gives the NamedTuple of its fields a kernel takes."""

    __slots__ = ()
    View = None

    def view(self):
        return self.View(*(getattr(self, name) for name in self.View._fields))

    def take(self, rows) -> "Table":
        """A copy of the table with its rows in the order ``rows`` (an index array)."""
        return type(self)(*(getattr(self, name)[rows] for name in self.View._fields))

    def copy(self) -> "Table":
        """A copy of the table (every array copied)."""
        return type(self)(*(getattr(self, name).copy() for name in self.View._fields))


def _view_type(cls) -> type:
    """The NamedTuple type ``<Table>View`` of a table's fields, in this module (numba's cache
    pickles a kernel's argument types by name)."""
    cls.View = collections.namedtuple(cls.__name__ + "View",
                                      [f.name for f in dataclasses.fields(cls)],
                                      module=__name__)
    return cls.View


@dataclass(slots=True)
class Material(Table):
    """The grains' current material, docs/model.md §3 (the names of ``CaseParams``).

    young E [Pa] of new contacts; ks_ratio nu = k_s/k_n [-] (YADE ``poisson``); alpha_b,
    alpha_t [-]: bending and twisting stiffness factors (YADE ``alphaKr``, ``alphaKtw``); mu
    [-]: friction coefficient tan(phi) given to new contacts; sigma_n, sigma_s [Pa]: tensile
    and shear strength of the cement.
    """

    young: float
    ks_ratio: float = 0.25
    alpha_b: float = 0.5
    alpha_t: float = 0.5
    mu: float = float(np.tan(np.radians(20.0)))
    sigma_n: float = 2.75e6
    sigma_s: float = 6.6e6

    def view(self):
        return self.View(*(float(getattr(self, name)) for name in self.View._fields))


MaterialView = _view_type(Material)


@dataclass(slots=True)
class Grains(Table):
    """Spheres.

    pos (N, 3) float64 [m]; vel (N, 3) [m/s] and angvel (N, 3) [rad/s] at half steps (leapfrog);
    ori (N, 4) unit quaternion (w, x, y, z), body to global; radius (N,) [m]; mass (N,) [kg];
    inertia (N,) [kg m^2] (2/5 m r^2); force (N, 3) [N] and torque (N, 3) [N m]: the contact
    force and torque of the last computed step (gravity excluded, as YADE's ``O.forces``).
    """

    pos: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    ori: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray
    torque: np.ndarray

    @classmethod
    def from_positions(cls, pos, radius, density):
        """Grains at rest with identity orientation; density [kg/m^3]. The grains own copies
        of pos and radius: the simulation moves and grows them in place."""
        pos = np.array(pos, dtype=np.float64, order="C")
        radius = np.array(radius, dtype=np.float64, order="C")
        n = len(radius)
        mass = 4.0 / 3.0 * np.pi * radius**3 * density
        ori = np.zeros((n, 4))
        ori[:, 0] = 1.0
        z3 = lambda: np.zeros((n, 3))  # noqa: E731
        return cls(pos, z3(), z3(), ori, radius, mass, 0.4 * mass * radius**2, z3(), z3())

    @property
    def n(self) -> int:
        return len(self.radius)


GrainsView = _view_type(Grains)


@dataclass(slots=True)
class Walls(Table):
    """Six axis-aligned planar walls.

    coord (6,) [m]: position of each plane along its axis; vel (6,) [m/s] along its axis;
    force (6, 3) [N]: contact force of the last step on each wall; young (6,) [Pa] and
    ks_ratio (6,) [-]: the walls' materials (YADE ``young``, ``poisson``); tan_phi (6,) [-]:
    wall friction (0: frictionless); servo (6,) bool: wall driven by the stress servo of
    docs/model.md §2; target (6,) [Pa]: its target stress; vmax (6,) [m/s]: its speed limit;
    place (6,) bool: a servo wall that feels no force is placed on the packing (its outermost
    grain's centre plus 0.99 of its radius) instead of travelling to it (the authors' script,
    ``CaseParams.wall_approach = 'place'``).
    """

    coord: np.ndarray
    vel: np.ndarray
    force: np.ndarray
    young: np.ndarray
    ks_ratio: np.ndarray
    tan_phi: np.ndarray
    servo: np.ndarray
    target: np.ndarray
    vmax: np.ndarray
    place: np.ndarray

    @classmethod
    def box(cls, lo, hi, young, ks_ratio=0.25, tan_phi=0.0):
        """Fixed frictionless walls on the faces of the box [lo, hi] (each (3,) [m])."""
        coord = np.array([lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]], dtype=np.float64)
        f6 = lambda v: np.full(N_WALLS, float(v))  # noqa: E731
        off = lambda: np.zeros(N_WALLS, dtype=np.bool_)  # noqa: E731
        return cls(coord, f6(0), np.zeros((N_WALLS, 3)), f6(young), f6(ks_ratio), f6(tan_phi),
                   off(), f6(0), f6(0), off())

    def extent(self) -> np.ndarray:
        """Box edge lengths (3,) [m] between opposite walls."""
        return self.coord[1::2] - self.coord[0::2]

    def area(self, w: int) -> float:
        """Current area [m^2] of wall w: the product of the two other box extents."""
        e = self.extent()
        return float(np.prod(np.delete(e, w // 2)))

    def stress(self, w: int) -> float:
        """Compressive normal stress [Pa] on wall w (force along its outward normal / area)."""
        sign = 1.0 if w % 2 else -1.0
        return sign * self.force[w, w // 2] / self.area(w)


WallsView = _view_type(Walls)


@dataclass(slots=True)
class Pairs(Table):
    """Sphere-sphere candidate pairs with their contact history (persistent table).

    The table holds every pair closer than r_i + r_j + skin at the last neighbour rebuild
    (neighbours.py); ``active`` marks the real contacts. Per pair: i < j (M,) int32;
    active (M,) int8; born (M,) int64 step of creation; normal (M, 3) unit, from i to j;
    un (M,) [m] overlap (positive in compression); fn (M,) [N] normal force (compression
    positive); fs (M, 3) [N] shear force on j; kn, ks (M,) [N/m]; kr, ktw (M,) [N m/rad];
    tan_phi (M,) [-]; q_ref (M, 4): q_1,0* q_2,0 of the grains' orientations q_1,0, q_2,0 at
    creation (``rotations.reference_orientation``); twist (M,) [rad] and
    bending (M, 3) [rad]: relative rotations since creation; bond (M,) int32: index into
    :class:`Bonds`, -1 if the contact carries no bond; shift (M, 3) int32: the image of grain j
    that i touches, in whole cell lengths (periodic cell, ``engine.cell``; 0 otherwise).
    """

    i: np.ndarray
    j: np.ndarray
    active: np.ndarray
    born: np.ndarray
    normal: np.ndarray
    un: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    kn: np.ndarray
    ks: np.ndarray
    kr: np.ndarray
    ktw: np.ndarray
    tan_phi: np.ndarray
    q_ref: np.ndarray
    twist: np.ndarray
    bending: np.ndarray
    bond: np.ndarray
    shift: np.ndarray

    @classmethod
    def empty(cls, m: int = 0):
        z = lambda *s: np.zeros((m, *s))  # noqa: E731
        return cls(np.zeros(m, np.int32), np.zeros(m, np.int32), np.zeros(m, np.int8),
                   np.zeros(m, np.int64), z(3), z(), z(), z(3), z(), z(), z(), z(), z(),
                   z(4), z(), z(3), np.full(m, -1, np.int32), np.zeros((m, 3), np.int32))

    @property
    def m(self) -> int:
        return len(self.i)

    def renumbered(self, new_index) -> "Pairs":
        """The table with grain g called ``new_index[g]``: a pair whose grains change order is
        turned round so that i < j again (its normal, shear force, bending and image shift
        change sign, its reference orientation q_1,0* q_2,0 becomes its conjugate; the twist
        theta . n keeps its sign), rows in the old order."""
        i, j = new_index[self.i], new_index[self.j]
        turn = i > j
        out = self.copy()
        out.i[:], out.j[:] = np.where(turn, j, i), np.where(turn, i, j)
        for name in ("normal", "fs", "bending", "shift"):
            getattr(out, name)[turn] *= -1
        out.q_ref[turn, 1:] *= -1
        return out


PairsView = _view_type(Pairs)


@dataclass(slots=True)
class WallContacts(Table):
    """Sphere-wall contacts, dense (N, 6): one slot per grain and wall.

    active (N, 6) int8; sign (N, 6) int8: the stored normal is ``sign * e_axis`` (from the
    wall towards the grain centre); un (N, 6) [m]; fn (N, 6) [N]; fs (N, 6, 3) [N] shear force
    on the grain; kn, ks (N, 6) [N/m]; tan_phi (N, 6) [-]. Walls carry no moments.
    """

    active: np.ndarray
    sign: np.ndarray
    un: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    kn: np.ndarray
    ks: np.ndarray
    tan_phi: np.ndarray

    @classmethod
    def empty(cls, n: int):
        z = lambda *s: np.zeros((n, N_WALLS, *s))  # noqa: E731
        return cls(np.zeros((n, N_WALLS), np.int8), np.zeros((n, N_WALLS), np.int8),
                   z(), z(), z(3), z(), z(), z())


WallContactsView = _view_type(WallContacts)


@dataclass(slots=True)
class Bonds(Table):
    """Cement bonds made at cementation (docs/model.md §5 f), kept after they break.

    i, j (B,) int32 grains; area (B,) [m^2] current bond surface A_b; area0 (B,) [m^2] at
    cementation; mode (B,) int8: INTACT, BROKEN_TENSION, BROKEN_SHEAR or BROKEN_CHEMICAL;
    step (B,) int64: step of breakage (-1 while intact). Strengths: tensile
    ``sigma_n * A_b`` [N], shear ``sigma_s * A_b`` [N].
    """

    i: np.ndarray
    j: np.ndarray
    area: np.ndarray
    area0: np.ndarray
    mode: np.ndarray
    step: np.ndarray

    @classmethod
    def empty(cls):
        return cls.new(np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))

    @classmethod
    def new(cls, i, j, area):
        b = len(area)
        area = np.asarray(area, dtype=np.float64)
        return cls(np.asarray(i, np.int32), np.asarray(j, np.int32), area.copy(), area.copy(),
                   np.zeros(b, np.int8), np.full(b, -1, np.int64))

    @property
    def intact(self) -> np.ndarray:
        return self.mode == INTACT

    def count(self, mode: int) -> int:
        return int(np.count_nonzero(self.mode == mode))

    def renumbered(self, new_index) -> "Bonds":
        """The table with grain g called ``new_index[g]`` (i < j kept)."""
        out = self.copy()
        i, j = new_index[self.i], new_index[self.j]
        out.i[:], out.j[:] = np.minimum(i, j), np.maximum(i, j)
        return out


BondsView = _view_type(Bonds)


@dataclass(slots=True)
class Cell(Table):
    """The periodic cell (``engine.cell``): an orthorhombic box whose faces wrap.

    size (3,) [m]: edge lengths L; vel_grad (3,) [1/s]: the diagonal velocity gradient
    eps' the cell deforms with (set by its servo or by hand); prev_vel_grad (3,) [1/s]: the
    gradient of the last motion step (YADE ``NewtonIntegrator.prevVelGrad``); rate (3,)
    [m/s]: eps' L at the last cell move, the velocity of a pair's image per cell length of
    shift; virial (3,) [N m]: sum over the step's contacts of f_a d_a (``cell.stress``);
    servo (3,) bool: face driven by the stress servo; target (3,) [Pa] its stress; vmax
    (3,) [m/s] its speed limit; periodic: whether the scene is periodic (a scene with walls
    has a cell of size 0 that nothing reads).
    """

    size: np.ndarray
    vel_grad: np.ndarray
    prev_vel_grad: np.ndarray
    rate: np.ndarray
    virial: np.ndarray
    servo: np.ndarray
    target: np.ndarray
    vmax: np.ndarray
    periodic: bool = False

    @classmethod
    def box(cls, size, periodic=True):
        """A cell of edge lengths ``size`` (3,) [m], at rest, no face on a servo."""
        z = lambda: np.zeros(3)  # noqa: E731
        return cls(np.array(size, dtype=np.float64), z(), z(), z(), z(),
                   np.zeros(3, np.bool_), z(), z(), bool(periodic))

    @classmethod
    def none(cls):
        """No periodic cell (a scene with walls)."""
        return cls.box(np.zeros(3), periodic=False)

    def view(self):
        return self.View(*(getattr(self, name) for name in self.View._fields[:-1]),
                         bool(self.periodic))

    def volume(self) -> float:
        """Lx Ly Lz [m^3]."""
        return float(np.prod(self.size))


CellView = _view_type(Cell)

class Tables(typing.NamedTuple):
    """The scene's tables as the kernels take them: the views of the grains, sphere pairs,
    bonds, walls, wall contacts and the periodic cell."""

    grains: tuple
    pairs: tuple
    bonds: tuple
    walls: tuple
    wall_contacts: tuple
    cell: tuple


#: fields added after states were first stored, and their value in such a state
LATER_FIELDS = {("p_", "shift"): lambda arrays: np.zeros((len(arrays["p_i"]), 3), np.int32),
                **{("cell_", f.name): (lambda arrays, f=f: getattr(Cell.none(), f.name))
                   for f in dataclasses.fields(Cell)}}


def to_arrays(obj, prefix: str) -> dict:
    """Flatten a state dataclass into ``{prefix + field: array}`` (for checkpoints)."""
    return {prefix + f.name: np.asarray(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


def from_arrays(cls, arrays: dict, prefix: str):
    """Inverse of :func:`to_arrays`; a field added later (:data:`LATER_FIELDS`) takes the
    value it means in a state written before it; a state written without another field (by
    another version of debond) is refused with the fields named."""
    arrays = dict(arrays)
    for f in dataclasses.fields(cls):
        if prefix + f.name not in arrays and (prefix, f.name) in LATER_FIELDS:
            arrays[prefix + f.name] = LATER_FIELDS[prefix, f.name](arrays)
    missing = [prefix + f.name for f in dataclasses.fields(cls) if prefix + f.name not in arrays]
    if missing:
        from demcore.errors import StateError

        raise StateError(f"the state lacks {missing}: it was written by another version of "
                         "debond; prepare it again")
    return cls(**{f.name: np.array(arrays[prefix + f.name]) for f in dataclasses.fields(cls)})
