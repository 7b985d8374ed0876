"""Convergence of the rotation sub-steps (docs/model.md, "Time stepping").

``--extents``: the shipped sled scenario (1000 chaffs, 2 s, interference on) with 1, 2,
4 and 8 sub-steps; the largest relative difference of the extents from 8 sub-steps at
each paper time.

``--order``: 64 chaffs for 20 ms without interference and ground; the median error of
the plate normal and of omega against 64 sub-steps, and its ratio per halving of h
(4 for second order, 2 for first). Extra ``--set`` overrides pick the case, e.g.
``--set rotation.model=euler --set aero.enabled=false`` for free rotation.
"""

import argparse

import numpy as np

from taichi_chaff import run

TIMES = (0.05, 0.2, 0.5, 1.0, 2.0)
COLUMNS = ("x_p98", "y_p98", "z_p98", "x_len", "z_len")


def extents(substeps: tuple[int, ...]) -> None:
    rows = {}
    for n in (*substeps, 8):
        res = run(None, overrides=[f"rotation.substeps={n}", "cameras=[]",
                                   "output.snapshots=false"], plots=False)
        rows[n] = np.array([[res.at(t)[c] for c in COLUMNS] for t in TIMES])
        print(f"{n} sub-steps: {res.wall_time_s:.1f} s", flush=True)
    print("| sub-steps | " + " | ".join(f"{t} s" for t in TIMES) + " |")
    print("|---|" + "---|" * len(TIMES))
    for n in substeps:
        worst = np.abs(rows[n] / rows[8] - 1.0).max(axis=1) * 100.0
        print(f"| {n} | " + " | ".join(f"{w:.2f} %" for w in worst) + " |")


def order(extra: list[str]) -> None:
    def final(n):
        res = run(None, overrides=["interference.enabled=false", "ground.enabled=false",
                                   "chaff.count=64", f"rotation.substeps={n}",
                                   "time.duration_s=0.02", "time.output_interval_s=0.02",
                                   "cameras=[]", *extra], plots=False)
        st = res.snapshots[-1]
        return st.triad()[:, :, 1], st.omega

    ref = final(64)
    errs = []
    for n in (1, 2, 4, 8):
        nd, w = final(n)
        errs.append((np.median(np.linalg.norm(nd - ref[0], axis=1)),
                     np.median(np.linalg.norm(w - ref[1], axis=1))))
        print(f"{n} sub-steps: normal {errs[-1][0]:.3e}, omega {errs[-1][1]:.3e} rad/s")
    for k in range(len(errs) - 1):
        print(f"ratio {2 ** k} -> {2 ** (k + 1)}: normal {errs[k][0] / errs[k + 1][0]:.2f}, "
              f"omega {errs[k][1] / errs[k + 1][1]:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--extents", action="store_true")
    mode.add_argument("--order", action="store_true")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra scenario override (with --order)")
    args = parser.parse_args()
    if args.extents:
        extents((1, 2, 4))
    else:
        order(args.set)


if __name__ == "__main__":
    main()
