"""Case parameters, docs/model.md §2, §4-§6 and §8: one frozen record, checked at the door.

:func:`make_case` builds a :class:`CaseParams` (SI units) from a preset and overrides; a bad
value is refused with a ParameterError naming it, its value and the allowed range
(docs/style.md §5.9).
"""
import dataclasses
import difflib
import math
import numbers
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from demcore.errors import ParameterError, StateError

UM2 = 1e-12  # [m^2/um^2]: the bond-area law of docs/model.md §5 is written for A in um^2


class Cementation(NamedTuple):
    """A column of docs/model.md §5: modulus young [Pa], bonding probability p_c [-], and the mean
    m_log and deviation s_log [-] of ln(A_b / 1 um^2) (None when untreated: no bonds)."""

    young: float
    p_c: float
    m_log: float | None
    s_log: float | None


CEMENTATIONS = MappingProxyType({
    "untreated": Cementation(80e6, 0.0, None, None),
    "2T": Cementation(300e6, 0.13, 6.79, 0.70),
    "2MB": Cementation(320e6, 0.88, 7.69, 0.60),
    "11BB": Cementation(760e6, 0.98, 8.01, 0.88),
    "13BT": Cementation(860e6, 1.00, 8.44, 0.92),
    "13MB": Cementation(1000e6, 1.00, 8.77, 0.73),
})
"""Cementations of docs/model.md §5: name -> :class:`Cementation`."""

MODELS = ("global", "local", "constant")
SHEAR_FORMS = ("incremental", "total")
WALL_APPROACHES = ("close_in", "place")
BOUNDARIES = ("walls", "periodic")
_RANDOM_CLOSE_PACKING = 0.64   # solid fraction of a random close packing of spheres
SERVO_SCALINGS = ("fixed", "modulus")
SERVO_LAWS = ("constant", "stiffness")
AREA_SAMPLINGS = ("lognormal", "grid")
LOCAL_PREPARATIONS = ("cemented", "untreated")
AREA_GRID_POINTS = 20000
"""Points of the authors' script's A_b grid: numpy.linspace(100, 40000, 20000) um^2."""
PRESETS = MappingProxyType({
    "paper": MappingProxyType({}),
    # the authors' public script (docs/model.md §5, end): its tolerances and dA, the top and
    # lateral walls placed on the packing while they feel no force, a cap of 30 checks
    # (not a minimum) on each equilibrium of the dissolution, A_b drawn from its grid, the
    # local model's samples made at E_u
    "script": MappingProxyType({"tol_unbalanced": 0.015, "tol_pressure": 0.005,
                                "dA_late": 0.1, "dA_switch": 0.90, "wall_approach": "place",
                                "equilibrium_cap": 30, "min_checks": 1,
                                "area_sampling": "grid", "local_preparation": "untreated"}),
    # the speed knobs each of which, alone and all together, moves k0(xi) by less than its
    # seed-to-seed scatter under 'paper' (what each saves and moves: docs/time_vs_error.md):
    # a servo gain 10x, damping 0.2, dA 5x and 4x, one check per increment with the servo
    # gain following the modulus, equilibrium checked every 100 steps, the walls' speed
    # limits 4x, the servo's gain following the stiffness of the walls' contacts
    "fast": MappingProxyType({"servo_kp": 1e-8, "damping": 0.2, "dA_early": 0.1,
                              "dA_late": 0.2, "min_checks": 1, "servo_scaling": "modulus",
                              "check_interval": 100, "vmax_top": 2e-4, "vmax_lateral": 8e-5,
                              "servo_law": "stiffness"}),
})
"""Presets: name -> the values that differ from the dataclass defaults (the paper's)."""

STEPS = ("a", "f", "g", "h", "dissolution", "label", "theory", "probe", "run")
"""When a parameter first acts: in the preparation (docs/model.md §5: from step a, at the
cementation f, the confinement g, the lateral loading h), in the dissolution (§6), in the
theory measured beside it (``theory``) or the strength probes that branch from it
(``probe_*``: both leave the dissolution as it is), or never: ``preset`` only labels where the values came from (it names the case's files), and
a setting of the run (``threads``) changes how fast, not what, and names no file."""
RESULT_STEPS = ("a", "f", "g", "h", "dissolution", "label")
"""The steps whose parameters make a case's dissolution what it is: they name its files."""
THEORIES = ("off", "on")
"""``theory``: whether a case measures the constants of the two-phase model on its own
packing and stores the predictions beside its k0(xi) (:mod:`demcore.protocol.prediction`)."""
PROBE_PATHS = ("active", "passive", "triaxial")
"""The strength probes' stress paths (:mod:`demcore.protocol.probes`)."""

AXES = ("cementation", "pressure", "k0_init", "model", "seed")
"""The swept parameters: the axes of a study's grid and the scalar coordinates of every
results file (``demcore.results.schema.SCALAR_COORDS`` gives their units and names)."""

_DT_WHY = ("above ~1 the explicit integration of the stiffest contacts with a few neighbours is "
           "unstable; the engine also checks the critical step at run time")
_K0_WHY = ("k0 beyond the passive Rankine limit (1 + sin phi)/(1 - sin phi) ~ 2 for phi = 20 deg "
           "cannot be held by the packing; 3 leaves room for cement")
_MAX_SOLID_FRACTION = 0.74     # densest packing of equal spheres
_MIN_ACCEPTANCE = 1e-3         # share of the lognormal law inside the sampling bounds


@dataclass(frozen=True)
class _Range:
    """Allowed values ``lo <(=) value <(=) hi`` of a number, and the reason for the bounds."""

    lo: float = 0.0
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    why: str = ""

    def holds(self, value):
        above = value > self.lo if self.lo_open else value >= self.lo
        return above and (value < self.hi if self.hi_open else value <= self.hi)

    def text(self, name, units):
        lo, hi = ("<" if self.lo_open else "<="), ("<" if self.hi_open else "<=")
        bounds = f"{self.lo:g} {lo} {name} {hi} {self.hi:g}" + (f" {units}" if units else "")
        return bounds + (f" ({self.why})" if self.why else "")


def _param(units, check, kind=float, default=dataclasses.MISSING, acts="a", **older):
    """A dataclass field with its units (SI; '' for a pure number; or the scale a factor
    multiplies, e.g. 'R_mean/dt': the value times R_mean/dt), allowed values and type (read by
    the validation), and ``acts``, the first step of the procedure it acts in
    (:data:`STEPS`); a field whose default is None is optional. ``older=VALUE``: the field
    was added later, and files written before it (results, samples, YADE states) meant
    VALUE."""
    if acts not in STEPS:
        raise ValueError(f"acts = {acts!r}: expected one of {STEPS}")
    meta = {"units": units, "check": check, "kind": kind, "optional": default is None,
            "acts": acts, **older}
    return field(default=default, metadata=meta)


_POS = _Range(lo_open=True)
_UNIT = _Range(0.0, 1.0)
_COUNT = _Range(1, 10**9)
_DAMPING = _Range(0.0, 1.0, hi_open=True)
_MODULUS = _Range(0.0, 1e12, lo_open=True)
_FACTOR = _Range(0.0, 10.0)
_SMALL = _Range(0.0, 1.0, lo_open=True)
_TOL = _Range(0.0, 1.0, lo_open=True, hi_open=True)
_STRENGTH = _Range(0.0, 1e10)
_AREA = _Range(0.0, 1e-6, lo_open=True)
_PRESSURE = _Range(0.0, 1e8, True, why="the study spans 0.1-10 MPa; near 100 MPa overlaps "
                   "approach the radius for Em ~ 80-1000 MPa")
_ALPHA_WHY = ("a step's travel cancels the fraction alpha of the force error on the face's "
              "contacts alone: above 1 it overshoots")
_DA_UNITS = "e^m_log um^2"  # dA as a share of the bond-area law's median e^m_log um^2
_GRAINS = _Range(10, 10**6, why="3000 is the study's; more is beyond what this engine targets "
                 "in memory and time")


@dataclass(frozen=True)
class CaseParams:
    """Every parameter of one case, SI units (docs/model.md §2-§6); build it with
    :func:`make_case`.

    Case: ``cementation`` (a key of :data:`CEMENTATIONS`); ``pressure`` P_confinement [Pa];
    ``k0_init`` [-] target lateral/vertical stress ratio of step h; ``grains`` [-];
    ``model`` stiffness model of §6 ('global', 'local', 'constant'); ``preset`` the preset the
    values started from ('paper', 'script', 'fast'; a label only: the values are as given);
    ``seed`` [-] of the random generator.

    Material (§3, §5): ``young_override`` [Pa] Em for every cementation (None: the table);
    ``p_c_override`` [-] bonding probability (None: the table); ``young_untreated`` E_u [Pa];
    ``ks_ratio`` [-] Ks/Kn (YADE's ``poisson``, the nu of docs/model.md §3; not the packing's
    Poisson ratio);
    ``alpha_b``, ``alpha_t`` [-] bending and twisting stiffness factors; ``mu`` [-] friction
    coefficient tan(20 deg); ``sigma_n``, ``sigma_s`` [Pa] bond tensile and shear strengths;
    ``area_min``, ``area_max`` [m^2] bounds of the A_b sampling (100 and 40000 um^2);
    ``area_sampling`` 'lognormal' (docs/model.md §5 f: the law truncated to the bounds) or 'grid'
    (the authors' script: one of 20 000 evenly spaced surfaces of the bounds, weighted by the
    law's density); ``local_preparation`` (local model only) 'cemented' (docs/model.md §5-§6:
    grains at E_cem, then Em(A_b) per contact) or 'untreated' (the authors' script: grains
    and walls made at E_u, and each increment lowers a contact's modulus by dA (E_cem -
    E_u) / A_mean, floored at E_u: it stays at E_u; here E_cem = E_u for such a case).

    Grains, box, walls (§2): ``density`` [kg/m^3]; ``r_mean`` [m]; ``r_spread`` [-], radii
    uniform in [r_mean (1 - r_spread), r_mean (1 + r_spread)]; ``box_edge_3000`` [m] box edge
    for 3000 grains, scaled by (grains/3000)^(1/3); ``gravity`` [m/s^2] its magnitude;
    ``wall_young`` [Pa] the walls' modulus (None: follows the grains'); a periodic cell has
    neither walls nor gravity, and refuses either set to other than its default.

    Preparation (§5): ``n_ic`` [-] radius divisor at insertion; ``mu_ic`` [-] friction
    coefficient then; ``growth_interval`` [steps]; ``growth_unbalanced`` [-] unbalanced force
    below which radii grow; ``damping_ic`` [-] damping of steps b-d; ``damping`` [-] from step e;
    ``p_cementation_ratio`` [-] P_cementation / P_confinement.

    Integration (§3, §4): ``dt_factor`` [min(R)/sqrt(E/rho)] in
    dt = dt_factor min(R) / sqrt(E/rho);
    ``shear_form`` 'incremental' (YADE: F_s += -Ks du_s) or 'total' (F_s = Ks Delta_s);
    ``stiffness_interval`` [steps] between contact-stiffness updates; ``skin_factor`` [r_mean]
    neighbour skin over r_mean, ``growth_skin_factor`` [r_mean] the same during step c (speed
    knobs: the trajectory is the same bit for bit whatever the skin; a gas of growing
    grains moves far between rebuilds of its list, so step c takes a wider skin than the
    dense phases; timings in docs/time_vs_error.md).

    Equilibrium (§4, §6): ``tol_unbalanced`` [-]; ``tol_pressure`` [-] relative;
    ``check_interval`` [steps]; ``min_checks`` [-] checks before equilibrium may be declared;
    ``equilibrium_cap`` [-] checks after which a dissolution increment is taken as balanced
    whatever the test says (0: none; the authors' script: 30).
    Walls: ``wall_approach`` 'close_in' (docs/model.md §5: a servo wall travels from the box edge)
    or 'place' (the authors' script: while it feels no force it is placed on the packing);
    ``boundary`` 'walls' (docs/model.md §2: six rigid frictionless walls) or 'periodic' (the
    box's faces wrap: a periodic cell whose faces the servos drive, no walls, no gravity;
    docs/periodic.md).
    Servo (§2): ``servo_kp`` [m/N]; ``servo_kp_d`` [m/N] the top servo's gain in step d only
    (None: servo_kp; a speed knob: after c the packing is barely in contact, the wall closes
    in at kp (P_cementation - sigma_z) A / dt, and d takes steps in inverse proportion to
    P_cementation; measured in docs/study_3000.md);
    ``vmax_top``, ``vmax_lateral`` [R_mean/dt], v_max = factor R_mean/dt;
    ``servo_scaling`` 'fixed' (kp = servo_kp throughout: the paper, YADE's scripts) or
    'modulus' (in the dissolution kp = servo_kp E_cem / E_m, E_m the mean contact modulus of
    the stiffness model: the top wall's stiffness K scales with E_m for a linear contact law
    and a given fabric, so the servo's relaxation per step kp K stays what it was at E_cem
    while the bonds dissolve and the sample softens, up to 12.5x for 13MB);
    ``servo_law`` 'constant' (the gain kp above: the paper) or 'stiffness' (in every servo
    phase, from step d: kp = servo_alpha / K, K [N/m] the summed normal stiffness of the
    face's contacts, floored at E_cem r_mean, one contact of two mean grains: the face moves
    fast through a loose packing and carefully on a stiff one, whatever the target; kp,
    ``servo_kp_d`` and ``servo_scaling`` then do not act; ``engine.walls.Gain``);
    ``servo_alpha`` [-] the stiffness law's factor: the fraction of the force error a step's
    travel would cancel on the face's contacts alone.
    Dissolution (§6): ``dA_early``, ``dA_late`` [e^m_log um^2] dA over e^{m_log} um^2 before
    and after ``dA_switch`` [-] of the bonds are broken; ``max_snapshots`` [-] safety cap on
    increments.
    Theory (docs/theory.md §5, :mod:`demcore.protocol.prediction`): ``theory`` 'on' measures
    the two-phase model's constants on the case's own packing (K0,NC and K_el of its
    untreated twin, K_c, the split of the stresses at h) and stores the predictions beside
    the DEM's k0(xi); 'off' (default) does not.
    Strength probes (docs/strength.md, :mod:`demcore.protocol.probes`): ``probe_xi`` [-]
    the debonding factors, increasing in [0, 1], at whose first snapshot at or past each a
    copy of the state is driven along ``probe_paths`` (some of :data:`PROBE_PATHS`; empty
    ``probe_xi``: no probe); ``probe_inertial`` [-] the inertial number
    I = rate d sqrt(rho / p) that sets the strain rate; ``probe_strain`` [-] the strain
    limit of a path; ``probe_window`` [-] the strain over which a peak must hold.
    Run: ``threads`` [-] the engine's worker threads (the same bits on any count; below
    2000 grains one thread is the fastest, docs/performance.md).
    """

    cementation: str = _param("", CEMENTATIONS, str, acts="f")
    pressure: float = _param("Pa", _PRESSURE, acts="g")
    k0_init: float = _param("", _Range(0.0, 3.0, True, why=_K0_WHY), acts="h")
    grains: int = _param("", _GRAINS, int, 3000)
    model: str = _param("", MODELS, str, "global", acts="f")
    preset: str = _param("", tuple(PRESETS), str, "paper", acts="label")
    seed: int = _param("", _Range(0, 2**63 - 1, why="a NumPy seed is non-negative"), int, 0)
    young_override: float | None = _param("Pa", _MODULUS, default=None, acts="f")
    p_c_override: float | None = _param("", _UNIT, default=None, acts="f")
    young_untreated: float = _param("Pa", _MODULUS, default=CEMENTATIONS["untreated"].young,
                                   acts="f")
    local_preparation: str = _param("", LOCAL_PREPARATIONS, str, "cemented", older="cemented")
    ks_ratio: float = _param("", _UNIT, default=0.25)
    alpha_b: float = _param("", _FACTOR, default=0.5)
    alpha_t: float = _param("", _FACTOR, default=0.5)
    mu: float = _param("", _FACTOR, default=math.tan(math.radians(20.0)))
    sigma_n: float = _param("Pa", _STRENGTH, default=2.75e6)
    sigma_s: float = _param("Pa", _STRENGTH, default=6.6e6)
    area_min: float = _param("m^2", _AREA, default=100 * UM2, acts="f")
    area_max: float = _param("m^2", _AREA, default=40000 * UM2, acts="f")
    area_sampling: str = _param("", AREA_SAMPLINGS, str, "lognormal", acts="f",
                                older="lognormal")
    density: float = _param("kg/m^3", _Range(0.0, 1e5, True), default=2650.0)
    r_mean: float = _param("m", _Range(0.0, 1.0, True), default=100e-6)
    r_spread: float = _param("", _Range(0.0, 1.0, hi_open=True, why="r_min > 0"), default=0.25)
    box_edge_3000: float = _param("m", _Range(0.0, 10.0, True), default=2.8e-3)
    gravity: float = _param("m/s^2", _Range(0.0, 1e3), default=9.81)
    wall_young: float | None = _param("Pa", _MODULUS, default=None)
    n_ic: int = _param("", _Range(1, 10**4), int, 100)
    mu_ic: float = _param("", _FACTOR, default=0.05)
    growth_interval: int = _param("steps", _COUNT, int, 200)
    growth_unbalanced: float = _param("", _POS, default=0.1)
    damping_ic: float = _param("", _DAMPING, default=0.001)
    damping: float = _param("", _DAMPING, default=0.0)
    p_cementation_ratio: float = _param("", _SMALL, default=0.01)
    dt_factor: float = _param("min(R)/sqrt(E/rho)", _Range(0.0, 1.0, True, why=_DT_WHY),
                              default=0.6)
    shear_form: str = _param("", SHEAR_FORMS, str, "incremental")
    stiffness_interval: int = _param("steps", _COUNT, int, 100, acts="f")
    skin_factor: float = _param("r_mean", _Range(0.0, 10.0, True, why="a speed knob"),
                                default=0.1)
    growth_skin_factor: float = _param("r_mean", _Range(0.0, 10.0, True, why="a speed knob"),
                                       default=0.8, older=0.1)
    tol_unbalanced: float = _param("", _TOL, default=0.01)
    tol_pressure: float = _param("", _TOL, default=0.01)
    check_interval: int = _param("steps", _COUNT, int, 500)
    min_checks: int = _param("", _COUNT, int, 11, acts="dissolution")
    equilibrium_cap: int = _param("", _Range(0, 10**6), int, 0, acts="dissolution")
    wall_approach: str = _param("", WALL_APPROACHES, str, "close_in")
    boundary: str = _param("", BOUNDARIES, str, "walls", older="walls")
    servo_kp: float = _param("m/N", _SMALL, default=1e-9)
    servo_kp_d: float | None = _param("m/N", _SMALL, default=None, older="none")
    servo_scaling: str = _param("", SERVO_SCALINGS, str, "fixed", acts="dissolution",
                                older="fixed")
    servo_law: str = _param("", SERVO_LAWS, str, "constant", older="constant")
    servo_alpha: float = _param("", _Range(0.0, 1.0, lo_open=True, why=_ALPHA_WHY), default=0.5,
                                older=0.5)
    vmax_top: float = _param("R_mean/dt", _SMALL, default=5e-5)
    vmax_lateral: float = _param("R_mean/dt", _SMALL, default=2e-5)
    dA_early: float = _param(_DA_UNITS, _Range(0.0, 100.0, True), default=0.02,
                             acts="dissolution")
    dA_late: float = _param(_DA_UNITS, _Range(0.0, 100.0, True), default=0.05,
                            acts="dissolution")
    dA_switch: float = _param("", _UNIT, default=0.95, acts="dissolution")
    max_snapshots: int = _param("", _COUNT, int, 10000, acts="dissolution")
    theory: str = _param("", THEORIES, str, "off", acts="theory", older="off")
    probe_xi: tuple = _param("", _UNIT, tuple, (), acts="probe", older=())
    probe_paths: tuple = _param("", PROBE_PATHS, tuple, PROBE_PATHS, acts="probe",
                                older=PROBE_PATHS)
    probe_inertial: float = _param("", _Range(0.0, 1e-2, lo_open=True, why="above ~1e-2 a "
                                          "granular flow is no longer quasi-static"),
                                   default=1e-3, acts="probe", older=1e-3)
    probe_strain: float = _param("", _Range(0.0, 0.5, lo_open=True), default=0.15,
                                 acts="probe", older=0.15)
    probe_window: float = _param("", _Range(0.0, 0.5, lo_open=True), default=0.01,
                                 acts="probe", older=0.01)
    threads: int = _param("", _Range(1, 4096, why="the engine refuses more than numba may use "
                                     "here"), int, 1, acts="run", older=1)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _checked(f, getattr(self, f.name)))
        _check_consistency(self)

    @property
    def law(self):
        """The :class:`Cementation` table entry of this case."""
        return CEMENTATIONS[self.cementation]

    @property
    def young_cemented(self):
        """Contact modulus E_cem [Pa] after cementation: the override, else the table (§5).

        The untreated sample takes ``young_untreated`` (its table value by default), and so
        does a local-model case with ``local_preparation`` 'untreated' (the script's reading).
        """
        if self.model == "local" and self.local_preparation == "untreated":
            return self.young_untreated
        if self.young_override is not None:
            return self.young_override
        return self.young_untreated if self.cementation == "untreated" else self.law.young

    @property
    def p_c(self):
        """Probability [-] that a sphere-sphere contact bonds at step f: override, else table."""
        return self.law.p_c if self.p_c_override is None else self.p_c_override

    @property
    def box_edge(self):
        """Box edge [m]: ``box_edge_3000 (grains / 3000)^(1/3)`` (docs/model.md §2)."""
        return self.box_edge_3000 * (self.grains / 3000.0) ** (1.0 / 3.0)

    @property
    def p_cementation(self):
        """Top-wall target of steps d-f [Pa]: ``p_cementation_ratio * pressure`` (§5 d)."""
        return self.p_cementation_ratio * self.pressure

    @property
    def radius_range(self):
        """Bounds (r_min, r_max) [m] of the uniform radius law: r_mean (1 -/+ r_spread)."""
        return self.r_mean * (1.0 - self.r_spread), self.r_mean * (1.0 + self.r_spread)

    @property
    def skin(self):
        """Neighbour-list skin [m]: ``skin_factor * r_mean`` (speed only, not physics)."""
        return self.skin_factor * self.r_mean

    @property
    def growth_skin(self):
        """Neighbour-list skin [m] of step c: ``growth_skin_factor * r_mean`` (speed only)."""
        return self.growth_skin_factor * self.r_mean

    def dA_schedule(self, fraction_broken):
        r"""Bond-surface decrement dA [m^2] of one dissolution increment (docs/model.md §6).

        .. math:: dA = c \, e^{m_{log}} \, [\mu m^2] \times 10^{-12} \, [m^2/\mu m^2],
                  \quad c = dA_{early} \text{ if } f < dA_{switch} \text{ else } dA_{late}

        ``fraction_broken`` f [-] in [0, 1] is the share of the initial bonds broken so far;
        m_log is for A in um^2, hence the conversion to m^2.
        """
        if self.cementation == "untreated":
            raise StateError("dA_schedule: cementation 'untreated' has no bonds to dissolve")
        if not (isinstance(fraction_broken, numbers.Real) and 0.0 <= fraction_broken <= 1.0):
            raise ParameterError(f"fraction_broken = {fraction_broken!r} must be in [0, 1]")
        c = self.dA_early if fraction_broken < self.dA_switch else self.dA_late
        return c * math.exp(self.law.m_log) * UM2

    def sample_bond_areas(self, rng, n):
        r"""Draw n bond surfaces A_b [m^2] from the lognormal law of docs/model.md §5 f.

        .. math:: p(A) = \frac{1}{A s_{log} \sqrt{2\pi}}
                  \exp\left(-\frac{(\ln A - m_{log})^2}{2 s_{log}^2}\right),
                  \quad A \text{ in } \mu m^2,

        truncated to [area_min, area_max] by redrawing the values outside; with
        ``area_sampling`` 'grid' (the authors' script) one of :data:`AREA_GRID_POINTS` evenly
        spaced values of [area_min, area_max] with probability proportional to p(A) there.
        ``rng`` is a numpy Generator; returns (n,) float64 [m^2], zeros when untreated (no
        bonds).
        """
        if self.cementation == "untreated":
            return np.zeros(n)
        lo, hi = self.area_min / UM2, self.area_max / UM2
        if self.area_sampling == "grid":
            a = np.linspace(lo, hi, AREA_GRID_POINTS)
            m, s = self.law.m_log, self.law.s_log
            pdf = np.exp(-(np.log(a) - m) ** 2 / (2 * s * s)) / (a * s * np.sqrt(2 * np.pi))
            return rng.choice(a, size=n, p=pdf / pdf.sum()) * UM2
        areas = rng.lognormal(self.law.m_log, self.law.s_log, n)
        outside = (areas < lo) | (areas > hi)
        while outside.any():
            areas[outside] = rng.lognormal(self.law.m_log, self.law.s_log, int(outside.sum()))
            outside = (areas < lo) | (areas > hi)
        return areas * UM2

    def to_attrs(self):
        """Flat dict of netCDF-safe attributes (str, int, float); None is written 'none', a
        tuple as its items joined by commas ('0,0.5,1'; '' when empty)."""
        return {f.name: _attr(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def acting(self, steps):
        """The parameters that act in ``steps`` (some of :data:`STEPS`) as ``{name: value}``,
        as :meth:`to_attrs` writes them: what keys a stage of the case
        (:mod:`demcore.protocol.stages`)."""
        return {f.name: _attr(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.metadata["acts"] in steps}

    @classmethod
    def with_older(cls, attrs):
        """Stored parameters ``attrs`` with each parameter added after they were written (a
        field's ``older``) at the value such files meant."""
        return {**{f.name: f.metadata["older"] for f in dataclasses.fields(cls)
                   if "older" in f.metadata}, **attrs}

    @classmethod
    def from_attrs(cls, attrs):
        """Inverse of :meth:`to_attrs`; keys that are not parameters are ignored, and a
        parameter added after the file was written takes the value such files meant."""
        names = [f.name for f in dataclasses.fields(cls)]
        attrs = cls.with_older(attrs)
        missing = [name for name in names if name not in attrs]
        if missing:
            raise ParameterError(f"attributes lack the parameters {missing}")
        return cls(**{name: None if isinstance(attrs[name], str) and attrs[name] == "none"
                      else attrs[name] for name in names})


def make_case(cementation, pressure, k0_init, *, preset="paper", **overrides):
    """Build the :class:`CaseParams` of one case: the preset's values, then the overrides.

    Parameters
    ----------
    cementation : str
        A key of :data:`CEMENTATIONS`.
    pressure, k0_init : float
        P_confinement [Pa] and the lateral/vertical stress ratio [-] of step h.
    preset : str
        A key of :data:`PRESETS`: 'paper', 'script' or 'fast'.
    **overrides
        Other fields of :class:`CaseParams`; unknown names are refused.
    """
    _check_choice("preset", preset, tuple(PRESETS))
    names = [f.name for f in dataclasses.fields(CaseParams)]
    for name in overrides:
        if name not in names:
            raise ParameterError(f"unknown parameter '{name}'{_hint(name, names)}; see "
                                 "debond params")
    values = {**PRESETS[preset], **overrides}
    return CaseParams(cementation=cementation, pressure=pressure, k0_init=k0_init,
                      preset=preset, **values)


def _attr(value):
    """A parameter's value as a netCDF attribute: None as 'none', a tuple joined by commas."""
    if value is None:
        return "none"
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return value


def _checked_tuple(f, value):
    """A tuple field: a sequence, a comma-separated text ('0,0.5,1'; '' for none) or one
    number, of items that each pass the field's check (numbers in its range, increasing;
    or choices)."""
    if isinstance(value, str):
        value = [item.strip() for item in value.split(",") if item.strip()]
    elif isinstance(value, numbers.Real) and not isinstance(value, bool):
        value = [value]  # one value: --set probe_xi=0
    if not isinstance(value, (list, tuple)):
        raise ParameterError(f"{f.name} = {value!r} must be a list (e.g. 0,0.5,1)")
    check = f.metadata["check"]
    if isinstance(check, tuple):  # choices
        for item in value:
            if item not in check:
                raise ParameterError(f"{f.name} = {value!r}: unknown {item!r}; expected some of "
                                     f"{list(check)}{_hint(str(item), check)}")
        if len(set(value)) != len(value):
            raise ParameterError(f"{f.name} = {value!r} names a path twice")
        return tuple(str(item) for item in value)
    items = []
    for item in value:
        try:
            number = float(item)
        except (TypeError, ValueError):
            raise ParameterError(f"{f.name} = {value!r}: {item!r} is not a number") from None
        if isinstance(item, bool) or not (math.isfinite(number) and check.holds(number)):
            raise ParameterError(f"{f.name} = {value!r}: {item!r} is outside the allowed "
                                 f"range: {check.text(f.name, f.metadata['units'])}")
        items.append(number)
    if any(b <= a for a, b in zip(items, items[1:])):
        raise ParameterError(f"{f.name} = {value!r} must be increasing, each value once")
    return tuple(items)


def _checked(f, value):
    """The value of field f coerced to its type, or a ParameterError."""
    meta = f.metadata
    if value is None and meta["optional"]:
        return None
    kind = meta["kind"]
    if kind is tuple:
        return _checked_tuple(f, value)
    if kind is str:
        if not isinstance(value, str):
            raise ParameterError(f"{f.name} = {value!r} must be a string")
        _check_choice(f.name, value, tuple(meta["check"]))
        return value
    want, what = (numbers.Integral, "an integer") if kind is int else (numbers.Real, "a number")
    if isinstance(value, bool) or not isinstance(value, want):
        raise ParameterError(f"{f.name} = {value!r} must be {what}")
    value = kind(value)
    check = meta["check"]
    if not (math.isfinite(value) and check.holds(value)):
        units = f" {meta['units']}" if meta["units"] else ""
        raise ParameterError(f"{f.name} = {value!r}{units} is outside the allowed range: "
                             f"{check.text(f.name, meta['units'])}")
    return value


def _check_choice(name, value, options):
    if value not in options:
        raise ParameterError(f"unknown {name} {value!r}; expected one of {list(options)}"
                             f"{_hint(str(value), options)}")


def _hint(name, options):
    """'; did you mean X?' for the closest option (ignoring case), or ''."""
    same = [o for o in options if str(o).lower() == name.lower()]
    close = same or difflib.get_close_matches(name, options, n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _check_consistency(params):
    """Checks that involve several fields."""
    if params.area_min >= params.area_max:
        raise ParameterError(f"area_min = {params.area_min!r} m^2 must be below area_max = "
                             f"{params.area_max!r} m^2")
    if params.cementation == "untreated" and params.p_c_override not in (None, 0.0):
        raise ParameterError(f"p_c_override = {params.p_c_override!r} with cementation "
                             "'untreated': it has no bond-area law; use 0 or None")
    if params.cementation != "untreated":
        inside = _lognormal_share(params.law, params.area_min / UM2, params.area_max / UM2)
        if inside < _MIN_ACCEPTANCE:
            raise ParameterError(
                f"area bounds [{params.area_min!r}, {params.area_max!r}] m^2 keep {inside:.2g} of "
                f"the bond-area law of {params.cementation!r}; need >= {_MIN_ACCEPTANCE:g} to "
                "sample it")
    if params.servo_law == "stiffness" and params.servo_kp_d is not None:
        raise ParameterError(f"servo_kp_d = {params.servo_kp_d!r} m/N is a gain of the "
                             "constant servo law; with servo_law = 'stiffness' it would not "
                             "act: leave it out, or set servo_law = 'constant'")
    fraction = _solid_fraction(params)
    if params.boundary == "periodic":
        if params.wall_approach == "place":
            raise ParameterError("wall_approach = 'place' places a wall on the packing: with "
                                 "boundary = 'periodic' there is none; use 'close_in'")
        # a setting that cannot act in a cell would be recorded, and name other files, for
        # the same bits
        if params.wall_young is not None:
            raise ParameterError(f"wall_young = {params.wall_young!r} Pa is the walls' modulus: "
                                 "with boundary = 'periodic' there are no walls (the cell's "
                                 "faces wrap); leave it out")
        if params.gravity != CaseParams.__dataclass_fields__["gravity"].default:
            raise ParameterError(f"gravity = {params.gravity!r} m/s^2: a periodic cell has no "
                                 "gravity (a bulk element has no floor, docs/periodic.md); "
                                 "leave it out with boundary = 'periodic'")
        # the cell keeps Lx = Ly = box_edge and shrinks along z to at least the random close
        # packing; a grain must not touch two images of another (engine.cell)
        cut = 2.0 * params.radius_range[1] + max(params.skin, params.growth_skin)
        height = params.box_edge * min(1.0, fraction / _RANDOM_CLOSE_PACKING)
        if height < 2.0 * cut:
            raise ParameterError(
                f"grains = {params.grains}: a periodic cell of {params.grains} grains is about "
                f"{height:.3g} m high once dense, narrower than twice the largest cut-off "
                f"(2 x {cut:.3g} m: a grain would touch two images of another); use "
                f"grains >= {math.ceil(params.grains * (2.0 * cut / height) ** 3)} with "
                "boundary = 'periodic'")
    if fraction > _MAX_SOLID_FRACTION:
        raise ParameterError(
            f"r_mean = {params.r_mean!r} m, r_spread = {params.r_spread!r} and box_edge_3000 = "
            f"{params.box_edge_3000!r} m give a solid fraction {fraction:.3f} > "
            f"{_MAX_SOLID_FRACTION} (denser than the densest sphere packing)")


def _lognormal_share(law, lo, hi):
    """Probability [-] that ln A ~ N(m_log, s_log^2) falls in [ln lo, ln hi] (A in um^2)."""
    z_lo, z_hi = ((math.log(a) - law.m_log) / (law.s_log * math.sqrt(2.0)) for a in (lo, hi))
    return 0.5 * (math.erf(z_hi) - math.erf(z_lo))


def _solid_fraction(params):
    r"""Solid fraction [-] of the grains at full size in the initial box.

    .. math:: \phi = \frac{4 \pi N \langle r^3 \rangle}{3 L^3}, \quad
              \langle r^3 \rangle = \frac{(a + b)(a^2 + b^2)}{4} \text{ for } r \sim U[a, b]
    """
    a, b = params.radius_range
    mean_r3 = (a + b) * (a * a + b * b) / 4.0
    return params.grains * 4.0 * math.pi / 3.0 * mean_r3 / params.box_edge**3

