#!/usr/bin/env python3
"""Write a smooth arm26 motion (.mot, degrees) of any length, for timing
`tlbf invdyn` (docs/validation.md) and for the motion tests.

    python3 scripts/make_motion.py ROWS OUT.mot [--rate HZ]

Times are printed with 8 decimals, as OpenSim writes them, so the steps are
not exactly uniform and `--lowpass` goes through OpenSim's resampling."""
import argparse
import math


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("rows", type=int)
    ap.add_argument("out")
    ap.add_argument("--rate", type=float, default=120.0, help="samples per second (120)")
    a = ap.parse_args()
    with open(a.out, "w") as f:
        f.write("Coordinates\nversion=1\nnRows=%d\nnColumns=3\ninDegrees=yes\nendheader\n"
                "time\tr_shoulder_elev\tr_elbow_flex\n" % a.rows)
        for r in range(a.rows):
            t = r / a.rate
            shoulder = 30.0 * math.sin(2 * math.pi * 0.5 * t)
            elbow = 45.0 + 40.0 * math.sin(2 * math.pi * 0.3 * t + 0.4)
            f.write("%.8f\t%.8f\t%.8f\n" % (t, shoulder, elbow))


if __name__ == "__main__":
    main()
