"""State for state against YADE 2023.02a: the engine run from a recorded state must follow
YADE's own record (validation/data/*.npz, recorded by YADE from the same scene).

Expected values are YADE's; tolerances (validation/tolerances.py) allow the round-off of a
different summation order, amplified by the packing's dynamics, and nothing more: contact
sets and bond states must be identical.
"""
import subprocess
import sys
from pathlib import Path

import pytest

from validation import tolerances
from validation.yade_crosscheck import crosscheck

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("fixture", ["cemented_500.npz", "cemented_3000.npz"])
def test_engine_follows_yade_record(fixture):
    """Positions, velocities, spins, contact forces, moments, contacts and bonds after each
    recorded step (1, 10, 100, 1000 for the 500-grain sample; 10 for the 3000-grain one)."""
    result = crosscheck(DATA / fixture)
    assert result, "the fixture holds no state after the first"
    for step, diffs in result.items():
        for quantity, value in diffs.items():
            assert value <= tolerances.YADE[quantity](step), (fixture, step, quantity, value)


def test_crosscheck_command_exit_status():
    """`python -m validation.yade_crosscheck FIXTURE` prints a table and exits 0 within
    tolerance (other recorded samples are put to the same command)."""
    out = subprocess.run([sys.executable, "-m", "validation.yade_crosscheck",
                          str(DATA / "cemented_500.npz")], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1])
    assert out.returncode == 0, out.stdout + out.stderr
    assert "shear_force" in out.stdout and "beyond tolerance" not in out.stdout
