"""Tests of demcore.oedometer.stalled: when a servo target is declared out of reach."""
import numpy as np

from demcore.oedometer import STALL_CHECKS, stalled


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
