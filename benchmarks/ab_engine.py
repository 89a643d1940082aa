"""Engine-loop speed of two checkouts, timed alternately in the same window (an A/B comparison).

On a shared machine the host's fast and slow phases last seconds (docs/design.md, "Measuring
speed on a shared machine"), so two separate benchmark runs compare phases, not code. This starts
one process per checkout (each imports its own ``enginelab`` and numba cache), brings both to the
rated point (100 % load, 1200 rpm, 1 degCA, fuel held), then asks them in turn, order swapped
each round, for a block of cycles and reads the CPU time each took.

    git worktree add /tmp/old HEAD~1
    .venv/bin/python benchmarks/ab_engine.py /tmp/old .          # [rounds] [cycles per block]

Prints each side's x real time (best and median block) and the median and quartiles of the
ratio old/new of the paired blocks' times (> 1: the second checkout is faster).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import os, sys, time
root = sys.argv[1]
sys.path.insert(0, root)
os.environ["ENGINELAB_DATA"] = os.path.join(root, "data")
import enginelab as el
from enginelab import engine_model as em
from enginelab.crankshaft import Load
assert os.path.realpath(el.__file__).startswith(os.path.realpath(root)), el.__file__
eng = el.Engine.load("man-5l16-24")
fuel = el.simulate_steady(eng, load=1.0)["fuel_per_cycle_mg"] * 1e-6
m = em._Model(eng, 1.0)
Y, evs = m.initial_state(1.0, 1200.0)
run = em.EngineRun(m, Y, evs, Load.power(500e3, 1200.0))
for _ in range(3):
    run.cycle(fixed_fuel=fuel)
print("ready", flush=True)
for line in sys.stdin:
    n = int(line)
    t0 = time.process_time()
    for _ in range(n):
        run.cycle(fixed_fuel=fuel)
    print((time.process_time() - t0) / n, flush=True)
"""


def main(old, new, rounds=80, block=10):
    roots = {"old": str(Path(old).resolve()), "new": str(Path(new).resolve())}
    procs = {
        k: subprocess.Popen(
            [sys.executable, "-c", CHILD, root],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for k, root in roots.items()
    }
    for k, p in procs.items():
        if p.stdout.readline().strip() != "ready":
            raise SystemExit(f"{roots[k]}: the engine model did not start")
    times = {k: [] for k in procs}
    for i in range(rounds):
        for k in ("old", "new") if i % 2 == 0 else ("new", "old"):
            procs[k].stdin.write(f"{block}\n")
            procs[k].stdin.flush()
            times[k].append(float(procs[k].stdout.readline()))
    for p in procs.values():
        p.stdin.close()
        p.wait()
    cycle_s = 120.0 / 1200.0
    for k, t in times.items():
        print(
            f"{k} ({roots[k]}): best {cycle_s / min(t):.1f} x real time, "
            f"median {cycle_s / statistics.median(t):.1f} x"
        )
    ratios = [a / b for a, b in zip(times["old"], times["new"])]
    q = statistics.quantiles(ratios, n=4)
    print(
        f"old/new time of the paired blocks: median {statistics.median(ratios):.3f}, quartiles "
        f"{q[0]:.3f}-{q[2]:.3f} ({rounds} rounds of {block} cycles each; > 1: new is faster)"
    )


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:5]))
