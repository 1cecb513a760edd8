"""State-for-state cross-check of the engine against a state recorded from YADE 2023.02a.

A fixture (format: ``validation/data/README.md``) holds a cemented oedometric sample and its
states after 1, 10, 100, 1000 YADE steps. We load the first state into a
:class:`demcore.engine.simulation.Simulation`, run the same number of steps and compare grain positions,
velocities, angular velocities, contact forces, moments, the contact set and the bonds.

Usage: ``python -m validation.yade_crosscheck FIXTURE.npz`` prints the largest relative
difference per quantity and step, and exits 1 when one exceeds its tolerance
(:data:`validation.tolerances.YADE`).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from demcore.engine.simulation import Simulation
from demcore.engine.state import N_WALLS
from demcore.yade import load_fixture, simulation_from_state


def contact_record(sim: Simulation) -> dict:
    """The engine's real contacts keyed by YADE ids (id1, id2), in the fixture's terms."""
    out = {}
    p, g = sim.pairs, sim.grains
    for k in np.flatnonzero(p.active):
        m = p.ktw[k] * p.twist[k] * p.normal[k]
        out[(p.i[k] + N_WALLS, p.j[k] + N_WALLS)] = dict(
            normalForce=p.fn[k] * p.normal[k], shearForce=p.fs[k].copy(), moment=m + p.kr[k] * p.bending[k],
            bonded=p.bond[k] >= 0)
    c = sim.wall_contacts
    for gi, w in zip(*np.nonzero(c.active)):
        nvec = np.zeros(3)
        nvec[w // 2] = c.sign[gi, w]
        out[(w, gi + N_WALLS)] = dict(normalForce=c.fn[gi, w] * nvec, shearForce=c.fs[gi, w].copy(),
                                      moment=np.zeros(3), bonded=False)
    del g
    return out


def _rel(a, b, scale):
    """Largest |a - b| over the scale of the quantity (its largest magnitude in the record)."""
    return float(np.max(np.abs(a - b)) / scale) if a.size else 0.0


def compare(sim: Simulation, rec: dict) -> dict:
    """Largest relative differences between the engine and one recorded YADE state."""
    g = slice(N_WALLS, None)
    gr = sim.grains
    res = {}
    for name, mine in (("pos", gr.pos), ("vel", gr.vel), ("angvel", gr.angvel)):
        ref = rec[name][g]
        if name == "pos":  # positions: relative to the grain radius, the length that matters
            res[name] = float(np.max(np.abs(mine - ref)) / np.mean(rec["radius"][g]))
        else:
            res[name] = _rel(mine, ref, np.max(np.abs(ref)))
    mine = contact_record(sim)
    ids = [tuple(x) for x in rec["c_ids"]]
    res["contacts_missing"] = float(len(set(ids) - set(mine)))
    res["contacts_extra"] = float(len(set(mine) - set(ids)))
    both = [(k, t) for k, t in enumerate(ids) if t in mine]
    kk = np.array([k for k, _ in both], dtype=int)
    for name, key, ref in (("normal_force", "normalForce", rec["c_normalForce"]),
                           ("shear_force", "shearForce", rec["c_shearForce"]),
                           ("moment", "moment", rec["c_moment_twist"] + rec["c_moment_bending"])):
        a = np.array([mine[t][key] for _, t in both])
        res[name] = _rel(a, ref[kk], np.max(np.linalg.norm(ref, axis=1)))
    bonded_mine = np.array([mine[t]["bonded"] for _, t in both])
    res["bond_mismatch"] = float(np.count_nonzero(bonded_mine != rec["c_bonded"][kk]))
    return res


def crosscheck(path, steps=None):
    """{step: differences} after running the engine from the first recorded state."""
    meta, states = load_fixture(path)
    first = min(states)
    sim = simulation_from_state(meta, states[first])
    out = {}
    for s in sorted(states):
        if s == first or (steps is not None and s not in steps):
            continue
        sim.run(s - sim.step)
        out[s] = compare(sim, states[s])
    return out


def main(argv=None):
    from validation.tolerances import YADE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fixture")
    args = ap.parse_args(argv)
    res = crosscheck(args.fixture)
    bad = []
    for s, diffs in res.items():
        for q, v in diffs.items():
            tol = YADE[q](s)
            flag = "" if v <= tol else "  <-- beyond tolerance"
            print(f"step {s:5d}  {q:17s} {v:10.3e}  (tol {tol:.1e}){flag}")
            if v > tol:
                bad.append((s, q))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
