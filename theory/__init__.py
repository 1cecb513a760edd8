"""Theory for the debond validation, docs/model.md §9: closed forms and reference values.

Pure numpy/scipy, no numba. Modules:

* :mod:`theory.elastic`: elastic k0, Jaky, Rankine (docs/theory_anchors.md §3);
* :mod:`theory.superposition`: Vaughan & Kwan superposition and the two-phase debonding
  model (docs/theory_anchors.md §1-§2);
* :mod:`theory.failure`: Mohr-Coulomb with cohesion, first failure along k0(xi) (§3);
* :mod:`theory.fault`: slip tendency of a pre-existing fault (critical plane, plane of a
  given dip) against Byerlee's friction, and the first crossing of a sampled path with a
  piecewise-linear limit (docs/theory.md §9);
* :mod:`theory.jamming`: jamming reference values, scaling laws and fits (§5);
* :mod:`theory.lattice`: the elastic constants of an FCC lattice of contact springs (the
  periodic cell's analytic check, docs/theory.md §7).

``docs/theory.md`` gives the derivations.
"""

from theory.elastic import (
    jaky,
    k0_elastic,
    k0_elastic_window,
    NU_WINDOW,
    nu_from_k0,
    rankine_active,
    rankine_passive,
)
from theory.failure import (
    failure_margin,
    first_failure_xi,
    is_failed,
    k_active,
    k_passive,
    mohr_circle,
)
from theory.fault import (
    BYERLEE,
    Crossing,
    critical_dip,
    first_crossing,
    plane_stress,
    reactivation_window,
    slip_tendency_k0,
    slip_tendency_max,
    slip_tendency_plane,
)
from theory.jamming import (
    REFERENCES,
    Reference,
    fit_phi_j,
    fit_power_law,
    mean_overlap_over_d,
    pressure_vs_phi,
    stiffness_number,
    z_excess,
)
from theory.superposition import (
    LoadingStresses,
    bond_share,
    k0_attr,
    two_phase_k0,
    two_phase_k0_final,
    two_phase_k0_final_from_stresses,
    two_phase_k0_linear,
    two_phase_k0_split,
    two_phase_loading_stresses,
    vaughan_kwan_k0,
)

__all__ = [
    "BYERLEE",
    "Crossing",
    "REFERENCES",
    "LoadingStresses",
    "Reference",
    "bond_share",
    "critical_dip",
    "failure_margin",
    "first_crossing",
    "first_failure_xi",
    "fit_phi_j",
    "fit_power_law",
    "is_failed",
    "jaky",
    "k0_attr",
    "k0_elastic",
    "k0_elastic_window",
    "NU_WINDOW",
    "k_active",
    "k_passive",
    "mean_overlap_over_d",
    "mohr_circle",
    "nu_from_k0",
    "plane_stress",
    "pressure_vs_phi",
    "rankine_active",
    "rankine_passive",
    "reactivation_window",
    "slip_tendency_k0",
    "slip_tendency_max",
    "slip_tendency_plane",
    "stiffness_number",
    "two_phase_k0",
    "two_phase_k0_final",
    "two_phase_k0_final_from_stresses",
    "two_phase_k0_linear",
    "two_phase_k0_split",
    "two_phase_loading_stresses",
    "vaughan_kwan_k0",
    "z_excess",
]
