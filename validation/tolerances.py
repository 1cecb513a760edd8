"""Tolerances of the validation suite, each with its reason (docs/style.md §5.13)."""

#: the shadow run's kick [-] (of one grain's radius) that measures a scene's chaos: 1e-15 is
#: lost in the rounding of a 3000-grain box's coordinates (no chaos at all by step 10); 1e-13
#: moves the grain by 1e-17 m, and its effect grows like the two codes' difference does
#: (measured on cemented_500, cemented_3000 and moving_lateral_500: within 0.03-3 x of it at
#: steps 10 to 1000).
KICK = 1e-13
#: relative difference two codes summing the same forces in another order reach in the first
#: steps, before chaos dominates: measured 2e-14 at step 1 and 3e-13 at step 10 on all three
#: fixtures (a one-grain kick cannot stand for a difference spread over every contact there);
#: 1e-12 is three times the largest.
ROUNDOFF = 1e-12
#: units in the last place by which the round-off floor's shadow run turns each orientation
#: quaternion's components (validation.yade_crosscheck.spread_roundoff): the relative
#: rotation of a contact is q1 q_ref q2* in debond and (q1 q1_0*)(q2_0 q2*) normalised in
#: YADE, two and four roundings of products of unit quaternions; 4 ulps covers them. On a
#: freshly bonded sample (periodic_strain_300: rotations since bonding <= 4e-6 rad) this
#: round-off is 6e-11 of the largest moment at step 1, which the one-grain kick does not
#: reach (1e-12)
ORIENTATION_ULPS = 4.0
#: how far above the chaos floor an agreement may lie: the code difference is at most 3x the
#: kicked run's difference in the fixtures (above); 10x leaves room for a scene that amplifies
#: differently, and a wrong law term shows at 1e-6 or more from the first step (ks 1 % off:
#: 1e-2 in the shear forces).
CHAOS_FACTOR = 10.0
#: counts (contacts made or lost, bonds in another state): exact while the kicked run makes
#: none, and once chaos flips contacts at the edge of touching and bonds at the edge of
#: breaking, CHAOS_FACTOR times as many as the kicked run flips. Measured on
#: loaded_500 (top and lateral wall moving, 60 bonds broken by step 4000): debond 3 / 11 / 1
#: contacts missing / extra / bonds against the kicked run's 2 / 7 / 2 at step 2000, 3 / 9 / 0
#: against 4 / 9 / 1 at step 4000, none before either
COUNTS = ("contacts_missing", "contacts_extra", "bond_mismatch")


def yade(quantity: str, chaos: float) -> float:
    """Tolerance of one cross-check quantity given the scene's chaos floor at that step (the
    kicked run's difference, a count for :data:`COUNTS`): CHAOS_FACTOR x chaos for a count
    (0 where the kicked run changes none), else max(ROUNDOFF, CHAOS_FACTOR x chaos)."""
    if quantity in COUNTS:
        return CHAOS_FACTOR * chaos
    return max(ROUNDOFF, CHAOS_FACTOR * chaos)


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

#: K_el of the untreated twin (a reload at the end of its virgin loading) against a reload of
#: the case's debonded state at the same P/E (test_theory_dem): two packings of one skeleton.
#: K_el scatters from seed to seed over 0.24-0.26 at 200 grains (docs/theory.md §5, 5
#: seeds: sd about 0.008); 0.02 is between two and three of those sd. The bonded sample's
#: reload at h (P/E_cem, no sliding) is 0.03 lower: a tolerance that hides that would not
#: tell the two states apart.
K_EL_REPEAT = 0.02
