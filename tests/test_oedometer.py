"""Tests of demcore.protocol.oedometer.stalled: when a servo target is declared out of reach."""
import numpy as np

from demcore.protocol.oedometer import STALL_CHECKS, stalled


def test_slow_steady_approach_is_not_a_stall():
    """A servo closing 2 % of its error per check (slower than any seen) keeps gaining."""
    errors = list(0.5 * 0.98 ** np.arange(3 * STALL_CHECKS))
    assert not any(stalled(errors[:n]) for n in range(1, len(errors) + 1))


def test_plateau_with_noise_is_a_stall():
    """A stress ratio the packing cannot pass: the error wanders about a plateau."""
    rng = np.random.default_rng(0)
    errors = list(0.55 + 0.01 * rng.standard_normal(STALL_CHECKS + 20))
    assert not stalled(errors[:STALL_CHECKS])  # too few checks to tell
    assert stalled(errors)


def test_slow_top_servo_in_step_d_is_not_declared_out_of_reach():
    """Issue 11: step d of a 2T, 1 MPa preparation (60 grains, paper values, checks every 50
    steps) moves the top wall slowly from the growth's overcompressed packing (sigma_z ~ 2 MPa)
    to P_cementation = 10 kPa: the servo error gains less than 1 % per 100 checks for a while,
    which the out-of-reach test of step h took for a stall ("no closer in the last 100 checks").
    With the lateral walls fixed any vertical stress is reachable, so d must converge."""
    from demcore.protocol.params import make_case
    from demcore.protocol.prepare import grow, initial_sample
    from demcore.engine.state import TOP

    p = make_case("2T", 1e6, 0.7, grains=60, check_interval=50)
    oedo = initial_sample(p, np.random.default_rng(p.seed))
    grow(oedo)
    oedo.sim.gravity[:] = (0.0, 0.0, -p.gravity)
    oedo.servo(TOP, p.p_cementation)
    start = oedo.sim.walls.stress(TOP)
    record = oedo.equilibrate("d")
    assert start > 100 * p.p_cementation  # the slow approach the old test stopped
    assert abs(record["sigma_z"] / p.p_cementation - 1.0) < p.tol_pressure
