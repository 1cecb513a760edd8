"""State-for-state cross-check of the engine against a state recorded from YADE 2023.02a.

A fixture (format: ``validation/data/README.md``) holds a cemented oedometric sample and its
states after 1, 10, 100, 1000 YADE steps. We load the first state into a
:class:`demcore.engine.Simulation`, run the same number of steps and compare grain positions,
velocities, angular velocities, contact forces, moments, the contact set and the bonds.

Usage: ``python -m validation.yade_crosscheck FIXTURE.npz`` prints the largest relative
difference per quantity and step, and exits 1 when one exceeds its tolerance
(:data:`validation.tolerances.YADE`).
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from demcore.engine import Material, Simulation
from demcore.state import Bonds, Grains, Pairs, WallContacts, Walls

N_WALLS = 6


def load_fixture(path):
    """(meta dict, {step: {key: array}}) from a YADE fixture file."""
    data = np.load(path)
    meta = json.loads(str(data["meta"]))
    steps = sorted({int(k.split("_")[0][1:]) for k in data.files if k[0] == "s" and "_" in k})
    states = {s: {k.split("_", 1)[1]: data[k] for k in data.files
                  if k.startswith(f"s{s}_")} for s in steps}
    for s in states.values():
        for k in ("radius", "mass", "inertia"):
            s[k] = data[k]
    return meta, states


def simulation_from_state(meta: dict, st: dict) -> Simulation:
    """A Simulation holding exactly the recorded state (grains, walls, contacts, bonds)."""
    g = slice(N_WALLS, None)
    radius = st["radius"][g]
    grains = Grains(st["pos"][g].copy(), st["vel"][g].copy(), st["angvel"][g].copy(),
                    st["ori"][g].copy(), radius.copy(), st["mass"][g].copy(),
                    st["inertia"][g][:, 0].copy(), st["force"][g].copy(),
                    st["torque"][g].copy())
    n = len(radius)
    wpos = st["pos"][:N_WALLS]
    lo = wpos[[0, 2, 4], [0, 1, 2]]
    hi = wpos[[1, 3, 5], [0, 1, 2]]
    walls = Walls.box(lo, hi, young=meta["young"], ks_ratio=meta["poisson"])
    walls.vel[5] = meta.get("top_vel", 0.0)
    material = Material(young=meta["young"], ks_ratio=meta["poisson"],
                        alpha_r=meta["alpha_kr"], alpha_t=meta["alpha_ktw"],
                        tan_phi=float(np.tan(np.radians(meta["friction_deg"]))),
                        sigma_n=meta["sigma_n"], sigma_s=meta["sigma_s"])
    ids = st["c_ids"]
    wall = ids[:, 0] < N_WALLS
    # sphere-wall contacts, dense (grain, wall)
    wc = WallContacts.empty(n)
    gi, wi, k = ids[wall, 1] - N_WALLS, ids[wall, 0], np.flatnonzero(wall)
    wc.active[gi, wi] = 1
    wc.sign[gi, wi] = np.sign(st["c_normal"][k, wi // 2]).astype(np.int8)
    wc.un[gi, wi] = st["c_penetrationDepth"][k]
    wc.fn[gi, wi] = np.einsum("ij,ij->i", st["c_normalForce"][k], st["c_normal"][k])
    wc.fs[gi, wi] = st["c_shearForce"][k]
    wc.kn[gi, wi], wc.ks[gi, wi] = st["c_kn"][k], st["c_ks"][k]
    wc.tan_phi[gi, wi] = st["c_tangensOfFrictionAngle"][k]
    # sphere-sphere contacts, sorted by (i, j)
    k = np.flatnonzero(~wall)
    k = k[np.lexsort((ids[k, 1], ids[k, 0]))]
    p = Pairs.empty(len(k))
    p.i[:], p.j[:] = ids[k, 0] - N_WALLS, ids[k, 1] - N_WALLS
    p.active[:] = 1
    p.normal[:] = st["c_normal"][k]
    p.un[:] = st["c_penetrationDepth"][k]
    p.fn[:] = np.einsum("ij,ij->i", st["c_normalForce"][k], st["c_normal"][k])
    p.fs[:] = st["c_shearForce"][k]
    for name in ("kn", "ks", "kr", "ktw"):
        getattr(p, name)[:] = st["c_" + name][k]
    p.tan_phi[:] = st["c_tangensOfFrictionAngle"][k]
    p.q1_0[:], p.q2_0[:] = st["c_initialOrientation1"][k], st["c_initialOrientation2"][k]
    p.twist[:], p.bending[:] = st["c_twist"][k], st["c_bending"][k]
    bonded = st["c_bonded"][k]
    bonds = Bonds.new(p.i[bonded], p.j[bonded], st["c_normalAdhesion"][k][bonded] / meta["sigma_n"])
    p.bond[bonded] = np.arange(bonded.sum(), dtype=np.int32)
    return Simulation(grains, walls, material, meta["dt"], gravity=meta["gravity"],
                      damping=meta["damping"], pairs=p, wall_contacts=wc, bonds=bonds)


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
