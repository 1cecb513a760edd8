"""The periodic cell's cost: against the walls at the same size, and at ten times the size.

    python benchmarks/bench_boundary.py walls WALLS.sample.npz PERIODIC.sample.npz [--rounds R]
    python benchmarks/bench_boundary.py size PERIODIC.sample.npz [--copies 10] [--steps S]
        [--rounds R]

``walls``: two prepared samples of the same grain count (``debond run --prepare-only``, one
with ``--set boundary=periodic``), each advanced as the dissolution advances it
(``Oedometer.advance``: servo, stiffness updates), on one thread, in alternating rounds, each
its own process (``bench_core.engine_rate``) so both see the same machine load. Prints each
round's steps/s, the time per step and per contact, and the ratio periodic / walls of the
time per step (the best round of each). The last line reads ``ratio: X``.

``size``: a periodic sample and ``copies`` of it side by side along x in a cell ``copies``
times as long (numbered in cell order, ``Simulation.sort_grains``; the contacts made afresh
from the overlaps, the bonded share of the sample's contacts bonded again with its bond
surfaces), stepped by ``Simulation.run`` on one thread and on two, in alternating rounds
(the best round of each): the time per contact and step of each size, the ratio of the
large to the small, the two-thread speed-up of the large one (bitwise the same state), and
the memory of the state per grain (every table's arrays and the step's scratch slots).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT))

from bench_core import _rate_in  # noqa: E402


def walls_against_periodic(walls, periodic, steps, rounds):
    from bench_core import scene

    info = {}
    for name, path in (("walls", walls), ("periodic", periodic)):
        sim, _ = scene(path)
        info[name] = (sim.grains.n, int(sim.pairs.active.sum()), bool(sim.cell.periodic))
        print(f"{name}: {Path(path).name}: {info[name][0]} grains, {info[name][1]} contacts, "
              f"periodic {info[name][2]}")
    if not (not info["walls"][2] and info["periodic"][2]):
        raise SystemExit("give a walls sample first, then a periodic one")
    best = {"walls": 0.0, "periodic": 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            rates = {}
            for name, path in (("walls", walls), ("periodic", periodic)):
                rates[name] = _rate_in(ROOT, str(Path(path).resolve()), steps,
                                       Path(tmp) / "pos.npy")
                best[name] = max(best[name], rates[name])
            print(f"round {r + 1}: " + ", ".join(
                f"{k} {v:7.1f} steps/s ({1e6 / v:6.1f} us/step, "
                f"{1e9 / v / info[k][1]:5.1f} ns/contact)" for k, v in rates.items()))
    ratio = best["walls"] / best["periodic"]
    print(f"ratio: {ratio:.3f} (time per step periodic / walls, best round of each)")
    return ratio


def replicated(path, copies):
    """A Simulation of ``copies`` of a periodic sample side by side along x, bonded afresh."""
    from bench_core import scene
    from demcore.engine.simulation import Simulation
    from demcore.engine.state import INTACT, Cell, Grains

    sim, _ = scene(path)
    g, c = sim.grains, sim.cell
    shift = np.arange(copies)[:, None, None] * np.array([c.size[0], 0.0, 0.0])
    pos = (g.pos[None] + shift).reshape(-1, 3)
    radius = np.tile(g.radius, copies)
    big = Grains.from_positions(pos, radius, 1.0)
    big.mass[:], big.inertia[:] = np.tile(g.mass, copies), np.tile(g.inertia, copies)
    cell = Cell.box(c.size * np.array([copies, 1.0, 1.0]))
    out = Simulation(big, sim.walls, sim.material, sim.dt, damping=sim.damping, kp=sim.kp,
                     skin=sim.skin, cell=cell, threads=1)
    out.sort_grains()  # in cell order, as the preparation numbers a packing
    out.run(1)
    active = np.flatnonzero(out.pairs.active)
    share = np.count_nonzero(sim.bonds.mode == INTACT) / max(1, int(sim.pairs.active.sum()))
    rng = np.random.default_rng(0)
    chosen = active[rng.random(len(active)) < share]
    out.make_bonds(chosen, rng.choice(sim.bonds.area0, len(chosen)))
    return out


def _memory(sim) -> int:
    """Bytes of every table's arrays and the scratch slots."""
    tables = (sim.grains, sim.pairs, sim.bonds, sim.walls, sim.wall_contacts, sim.cell)
    total = sum(np.asarray(getattr(t, f)).nbytes for t in tables for f in t.View._fields)
    return total + sum(a.nbytes for a in sim._scratch)


def _time(sim, steps, threads):
    sim.threads = threads
    sim.run(20)
    t = time.perf_counter()
    sim.run(steps)
    return (time.perf_counter() - t) / steps


def size_scaling(path, copies, steps, rounds):
    small, large = replicated(path, 1), replicated(path, copies)
    best = {"small": np.inf, "large": np.inf}
    for _ in range(rounds):  # alternating rounds, the best of each (a round only slows)
        for name, sim in (("small", small), ("large", large)):
            best[name] = min(best[name], _time(sim, steps, 1))
    per = {}
    for name, sim in (("small", small), ("large", large)):
        contacts = int(sim.pairs.active.sum())
        per[name] = best[name] / contacts
        print(f"{name}: {sim.grains.n} grains, {contacts} contacts, {len(sim.bonds.area)} bonds: "
              f"{best[name] * 1e6:.0f} us/step, {per[name] * 1e9:.1f} ns per contact and step, "
              f"{_memory(sim) / sim.grains.n:.0f} bytes per grain")
    print(f"cost per contact, large / small: {per['large'] / per['small']:.3f}")
    one, two = replicated(path, copies), replicated(path, copies)
    t1 = t2 = np.inf
    for _ in range(rounds):
        t1, t2 = min(t1, _time(one, steps, 1)), min(t2, _time(two, steps, 2))
    same = np.array_equal(one.grains.pos, two.grains.pos)
    print(f"two threads: {t1 / t2:.2f}x one thread on {one.grains.n} grains "
          f"(bitwise the same: {same})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    w = sub.add_parser("walls")
    w.add_argument("walls")
    w.add_argument("periodic")
    w.add_argument("--steps", type=int, default=2000)
    w.add_argument("--rounds", type=int, default=4)
    s = sub.add_parser("size")
    s.add_argument("periodic")
    s.add_argument("--copies", type=int, default=10)
    s.add_argument("--steps", type=int, default=300)
    s.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    if args.what == "walls":
        walls_against_periodic(args.walls, args.periodic, args.steps, args.rounds)
    else:
        size_scaling(args.periodic, args.copies, args.steps, args.rounds)


if __name__ == "__main__":
    main()
