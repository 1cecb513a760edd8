# -*- coding: utf-8 -*-
"""Record a YADE scene's states for the state-for-state cross-check.  Run INSIDE yade:

    yade -n -x -j1 benchmarks/yade_record.py SCENE.yade.gz OUT.npz [--steps=1,10,100,1000]
                   [--top-vel=V] [--lat-vel=V]

Loads the scene, gives the top wall (maxZ) and the lateral wall (maxX) the velocities asked
[m/s] (the other walls stay still), and writes the state before the first step and after each
listed step count in the fixtures' format (``validation/data/README.md``), interactions
included; ``meta`` gives every wall's velocity (``wall_vel``), so
``python -m validation.yade_crosscheck OUT.npz`` replays the same motion.
"""
import json
import os
import sys

import numpy as np

from yade import *  # noqa: F401,F403

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0] if sys.argv[0].endswith(".py")
                                                   else __file__)))
from yade_driver import save_state  # noqa: E402  (the fixtures' format, one state)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    opts = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--"))
    scene, out = args
    O.load(scene)
    steps = sorted(int(s) for s in opts.get("steps", "1,10,100,1000").split(","))
    vel = [0.0] * 6
    vel[5], vel[1] = float(opts.get("top-vel", 0.0)), float(opts.get("lat-vel", 0.0))
    for w, v in enumerate(vel):
        axis = [0.0, 0.0, 0.0]
        axis[w // 2] = v
        O.bodies[w].state.vel = Vector3(*axis)
    spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
    mat = spheres[0].material
    meta = dict(N=len(spheres), young=mat.young, poisson=mat.poisson, density=mat.density,
                friction_deg=float(np.degrees(mat.frictionAngle)), alpha_kr=mat.alphaKr,
                alpha_ktw=mat.alphaKtw, sigma_n=mat.normalCohesion, sigma_s=mat.shearCohesion,
                gravity=[0, 0, 0], damping=0.0, dt=O.dt, wall_vel=vel,
                notes="benchmarks/yade_record.py of %s" % os.path.basename(scene))
    for e in O.engines:
        if isinstance(e, NewtonIntegrator):
            meta["gravity"], meta["damping"] = list(e.gravity), e.damping
    merged, done = {}, 0
    for k in [0] + steps:
        if k > done:
            O.run(k - done, True)
            done = k
        tmp = out + ".part.npz"
        save_state(tmp, meta)
        with np.load(tmp) as part:
            for name in part.files:
                if name.startswith("s0_"):
                    merged["s%d_%s" % (k, name[3:])] = part[name]
                elif name in ("radius", "mass", "inertia"):
                    merged[name] = part[name]
        os.remove(tmp)
    merged["meta"] = np.array(json.dumps(meta))
    np.savez(out, **merged)
    print("yade_record: %s steps %s" % (out, steps))


main()
