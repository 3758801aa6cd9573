"""Step-size study of the drivetrain co-simulation (docs/cosim.md, "Choosing the communication step").

Runs the run-up scenario under the fmpy master at communication steps from 1e-5 to 1e-2 s
(statistics window 10 ms for all, so every step divides it) and prints, against the finest
step:
- the largest relative error of the windowed F_max of the four meshes, over the windows below
  the separation band (mesh frequency under --below Hz: there the motion is periodic and a
  difference is the coupling's error, not a different attractor);
- the largest relative error of the input speed w_in over the whole run;
- the wall time per simulated second;
and marks a step at which the run fails or the speeds leave 0.5 x ... 2 x the reference as
unstable.

    python benchmarks/cosim_step_size.py [--steps 1e-5,2e-5,...] [--below 1200] [--scenario runup]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.experiments.cosim import DEFAULT_SYSTEM, run_cosim  # noqa: E402
from harness.fmi import FMUError  # noqa: E402

STEPS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
WINDOW = 1e-2


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", default=",".join(repr(h) for h in STEPS))
    p.add_argument("--below", type=float, default=1200.0,
                   help="mesh frequency [Hz] below which the F_max error is taken")
    p.add_argument("--scenario", default="runup")
    args = p.parse_args()
    steps = sorted(float(x) for x in args.steps.split(","))
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for h in steps:
            try:
                results[h] = run_cosim(DEFAULT_SYSTEM, "fmpy", args.scenario,
                                       Path(tmp) / f"h{h:g}", step=h, window=WINDOW)
            except FMUError as exc:
                results[h] = str(exc).split(";")[0]
            print(f"step {h:g} s done", file=sys.stderr, flush=True)
    ref = results[steps[0]]
    f = ref.column("f_mesh")
    quiet = f < args.below
    print(f"{args.scenario}, window {WINDOW:g} s, errors against step {steps[0]:g} s, F_max "
          f"over windows below {args.below:g} Hz ({int(quiet.sum())} windows)")
    print(f"{'step [s]':>9} {'F_max err':>10} {'w_in err':>10} {'wall/sim s':>10}  note")
    for h in steps:
        r = results[h]
        if isinstance(r, str):
            print(f"{h:9.0e} {'-':>10} {'-':>10} {'-':>10}  failed: {r[:80]}")
            continue
        fmax = np.array([r.column(f"F_max{i}") for i in range(1, 5)])
        fref = np.array([ref.column(f"F_max{i}") for i in range(1, 5)])
        err_f = np.max(np.abs(fmax[:, quiet] / fref[:, quiet] - 1.0))
        w, wref = r.column("w_in"), ref.column("w_in")
        err_w = np.max(np.abs(w - wref)) / np.max(np.abs(wref))
        unstable = not np.all((w > 0.5 * wref) & (w < 2.0 * wref))
        print(f"{h:9.0e} {err_f:10.2e} {err_w:10.2e} {r.wall_per_simulated_second:10.3f}  "
              f"{'unstable' if unstable else ''}")
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
