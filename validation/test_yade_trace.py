"""The first dissolution increment, step for step beside YADE (issue 14).

Physics checked: the loop around the contact laws at the start of the dissolution (MODEL.md
§6): the bond surfaces shrink by dA (bonds at A_b <= 0 broken), the global stiffness model
sets every contact's moduli and the time step, the top servo holds P with the lateral wall
fixed, and every ``stiffness_interval`` steps the model follows the bonds the loading broke.
Expected values: YADE 2023.02a's own states through that increment
(``validation/data/yade_trace_60.npz``: ``benchmarks/yade_driver.py --trace``, 13MB, 1 MPa,
k0_init 0.7, 60 grains, seed 1, preset fast; after 1, 10, 100 and 1000 steps), started
from its state after h (``yade_trace_60_after_h.npz``). Tolerance: the cross-check's
(``validation.tolerances.yade``): round-off (1e-12), or ten times the chaos floor of the same
step, a shadow run with one grain moved by 1e-13 of its radius. Measured when recorded:
positions 1.1e-15 / 8.5e-15 / 1.1e-12 of R after 1 / 100 / 1000 steps (floor 8.9e-14,
3.6e-14, 2.7e-12). The moment at step 1 is left out: YADE's record holds the moment computed
with the stiffness before that step's update, the engine's table the one after.

The planted change is the phase debond used until issue 14 found it: the stiffness model
applied after the motion of every 100th step counted from the call, not inside the step
(YADE's PyRunner sits before the NewtonIntegrator). The bonds the increment breaks in its
first step then soften the sample 100 steps late; the positions differ by 1e-6 R after one
step and 1e-4 R after 100, far beyond the floor.
"""
from pathlib import Path

import pytest

from demcore.protocol.params import CaseParams
from demcore.yade import load_fixture
from validation import tolerances
from validation.yade_crosscheck import dissolution_crosscheck

DATA = Path(__file__).parent / "data"
AFTER_H, TRACE = DATA / "yade_trace_60_after_h.npz", DATA / "yade_trace_60.npz"
#: the recorded sample has 12 of its 60 grains outside the box (the driver's growth phase c
#: never waited for the unbalanced force, issue 14); the two codes are compared on it as it
#: is, which needs no sound sample, until it is recorded again from a fixed driver
LEAKED = True
QUANTITIES = ("pos", "vel", "normal_force", "shear_force", "moment", "top_wall", "top_force",
              "contacts_missing", "contacts_extra", "bond_mismatch")


def params():
    return CaseParams.from_attrs(load_fixture(AFTER_H)[0]["params"])


def beyond(result):
    return [(n, q, diffs[q], tolerances.yade(q, chaos[q])) for n, (diffs, chaos) in
            result.items() for q in QUANTITIES if not (q == "moment" and n == 1)
            and diffs[q] > tolerances.yade(q, chaos[q])]


def old_phase(oedo, nsteps):
    """The planted change: moduli after the motion of each 100th step of the call."""
    every, done = oedo.params.stiffness_interval, 0
    while done < nsteps:
        k = min(every, nsteps - done)
        oedo.sim.run(k)
        oedo.update_moduli()
        done += k


@pytest.fixture(scope="module")
def traced():
    return dissolution_crosscheck(AFTER_H, TRACE, params(), leaked_ok=LEAKED)


def test_first_increment_follows_yade_step_for_step(traced):
    assert sorted(traced) == [1, 10, 100, 1000]
    assert beyond(traced) == []


def test_the_stiffness_update_after_the_motion_is_caught():
    planted = dissolution_crosscheck(AFTER_H, TRACE, params(), plant=old_phase,
                                     leaked_ok=LEAKED)
    caught = {(n, q) for n, q, _, _ in beyond(planted)}
    assert (1, "vel") in caught and (100, "pos") in caught, beyond(planted)
