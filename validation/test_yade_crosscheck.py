"""State for state against YADE 2023.02a: the engine run from a recorded state must follow
YADE's own record (validation/data/*.npz, recorded by YADE from the same scene).

Expected values are YADE's; the tolerance of each quantity at each step is the scene's own
chaos (a shadow run of the engine from the same state with one grain moved by 1e-13 of its
radius, ``validation.tolerances.yade``): two codes that evaluate the same laws differ by what
the packing makes of round-off, and nothing more. Contact sets and bond states must be
identical. ``moving_lateral_500.npz`` was recorded with the lateral wall moving
(``benchmarks/yade_record.py --lat-vel=-0.002``): its meta's wall velocity must be applied.
"""
import subprocess
import sys
from pathlib import Path

import pytest

from validation.yade_crosscheck import beyond, crosscheck

DATA = Path(__file__).parent / "data"
FIXTURES = ["cemented_500.npz", "cemented_3000.npz", "moving_lateral_500.npz"]


@pytest.mark.parametrize("fixture", FIXTURES)
def test_engine_follows_yade_record(fixture):
    """Positions, velocities, spins, contact forces, moments, contacts and bonds after each
    recorded step (1, 10, 100, 1000 for the 500-grain samples; 10 for the 3000-grain one)."""
    result = crosscheck(DATA / fixture)
    assert result, "the fixture holds no state after the first"
    assert not beyond(result), beyond(result)


def test_a_planted_law_change_is_caught_before_chaos_saturates():
    """ks 1 % off in every sphere-sphere contact: caught at step 1 already, where the chaos
    floor is 1e-12 and below."""
    def stiffer_shear(sim):
        sim.pairs.ks[:] *= 1.01

    result = crosscheck(DATA / "cemented_500.npz", steps={1, 10}, plant=stiffer_shear)
    caught = {(s, q) for s, q, *_ in beyond(result)}
    assert (1, "shear_force") in caught, beyond(result)


def test_ignoring_the_walls_velocity_is_caught():
    """The moving-wall fixture replayed with its walls at rest fails (normal forces 2e-3 off
    by step 100): the cross-check can tell that the meta's wall_vel is applied."""
    def walls_at_rest(sim):
        sim.walls.vel[:] = 0.0

    result = crosscheck(DATA / "moving_lateral_500.npz", steps={10, 100}, plant=walls_at_rest)
    assert any(q == "normal_force" for _, q, *_ in beyond(result))


def test_crosscheck_command_exit_status():
    """`python -m validation.yade_crosscheck FIXTURE` prints a table and exits 0 within
    tolerance (other recorded samples are put to the same command)."""
    out = subprocess.run([sys.executable, "-m", "validation.yade_crosscheck",
                          str(DATA / "cemented_500.npz")], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1])
    assert out.returncode == 0, out.stdout + out.stderr
    assert "shear_force" in out.stdout and "beyond tolerance" not in out.stdout
