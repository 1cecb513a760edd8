"""Tolerances of the validation suite, each with its reason (STYLE §5.13)."""


def _chaotic(step: int) -> float:
    """Relative tolerance after `step` steps from the same YADE state.

    Both codes evaluate the same formulas in double precision but sum contact forces in a
    different order, so they start 1e-16 apart; a dense packing amplifies such differences
    (measured on cemented_500: 1e-15 at step 1, 5e-14 at 100, 2e-7 at 1000 for velocities).
    The bound grows tenfold every 250 steps from 1e-9: 30-50x above what was measured, and
    orders of magnitude below what any modelling error gives (a wrong term shows at step 1
    at 1e-6 or more).
    """
    return 1e-9 * 10.0 ** (step / 250.0)


def _exact(step: int) -> float:
    """Counts (contacts created/erased, bonds broken) must match exactly."""
    return 0.0


YADE = {
    "pos": _chaotic, "vel": _chaotic, "angvel": _chaotic,
    "normal_force": _chaotic, "shear_force": _chaotic, "moment": _chaotic,
    "contacts_missing": _exact, "contacts_extra": _exact, "bond_mismatch": _exact,
}

#: contact duration of a linear-spring impact: the brief's 1 %; with dt = t_c/400 the
#: discrete detection and release cost at most 2 dt = 0.5 %.
CONTACT_DURATION = 0.01
#: restitution without damping: leapfrog is symplectic, the energy error of one impact is
#: O((omega dt)^2) ~ 6e-5 at dt = t_c/400, far below the brief's 1e-3.
RESTITUTION = 1e-3
#: total energy of an undamped frictionless gas over 1e5 steps (brief: 0.1 %).
ENERGY_DRIFT = 1e-3

#: k0 after full debonding against its prediction from the sample's skeleton (test_theory_dem):
#: YADE's incremental shear form makes the softening end 0.015 below the virgin loading it is
#: compared with (measured, docs/theory.md §5), and the final k0 of one 200-grain sample
#: scatters by 0.005 from seed to seed (0.007 RMS between two seeds, paper preset, 5 seeds,
#: benchmarks/time_vs_error.py). 0.03 is the first plus three times the second; the wrong
#: skeleton (the untreated material's K0,NC of 0.33 for 0.40) misses by 0.05.
K0_PREDICTION = 0.03
