"""Steps per second of the DEM core on a recorded YADE state, on one thread and on all.

    python benchmarks/bench_core.py [--fixture PATH] [--threads N] [--steps S]

Runs the engine on the fixture's first state (after a warm-up that compiles the kernels),
on one thread and on N threads (default: all cores), and checks that both give the same
answer (bitwise: the pair forces are summed in a fixed order). Where YADE is installed it
runs YADE on the same scene (``NAME.yade.gz`` beside the fixture, or in ../shared/fixtures)
with one thread and prints the ratio. The last line reads ``steps/s: N`` (one thread).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from demcore.yade import load_fixture, simulation_from_state  # noqa: E402


def engine_rate(path, threads, steps):
    """(steps/s, final positions) of the engine on `threads` threads."""
    meta, states = load_fixture(path)
    sim = simulation_from_state(meta, states[min(states)])
    sim.threads = threads
    sim.run(20)  # compile / warm up
    t = time.perf_counter()
    sim.run(steps)
    dt = time.perf_counter() - t
    return steps / dt, sim.grains.pos.copy(), sim


def yade_scene(path: Path):
    name = path.name.replace(".npz", ".yade.gz")
    for cand in (path.with_name(name), ROOT.parent / "shared" / "fixtures" / name):
        if cand.exists():
            return cand
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fixture", default=str(ROOT / "validation/data/cemented_3000.npz"))
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args(argv)
    path = Path(args.fixture)

    one, pos1, sim = engine_rate(path, 1, args.steps)
    print(f"fixture {path.name}: {sim.grains.n} grains, {int(sim.pairs.active.sum())} "
          f"sphere contacts, {int(sim.wall_contacts.active.sum())} wall contacts, "
          f"{len(sim.bonds.area)} bonds, features {sim.features}")
    print(f"debond  1 thread : {one:10.1f} steps/s")
    if args.threads > 1:
        many, posn, _ = engine_rate(path, args.threads, args.steps)
        same = np.array_equal(pos1, posn)
        print(f"debond {args.threads} threads: {many:10.1f} steps/s  (x{many / one:.2f}; "
              f"bitwise identical to 1 thread: {same})")
    scene = yade_scene(path)
    try:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from yade_runner import yade_steps_per_second
    except ImportError:
        yade_steps_per_second = None
    if scene is not None and yade_steps_per_second is not None:
        for fair in (False, True):
            res = yade_steps_per_second(str(scene), max(200, args.steps // 4), threads=1,
                                        fair=fair)
            if res:
                label = "verletDist 0.5 r_min" if fair else "as recorded"
                rate = res["steps_per_s"]
                print(f"YADE    1 thread : {rate:10.1f} steps/s ({label}); "
                      f"debond/YADE = {one / rate:.2f}")
    else:
        print("YADE not installed (or scene not found): no ratio")
    print(f"steps/s: {one:.1f}")


if __name__ == "__main__":
    main()
