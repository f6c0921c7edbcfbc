"""Print the Stevens-Lewis F-16 check case (book Table 3.5-2), a level-trim table over speed,
turn and pull-up trims, and the 10 s trim-hold drift.

    .venv/bin/python experiments/f16_model_check.py [--h-ft 0] [--xcg 0.35]
"""

import argparse

import numpy as np

from ppc_flight.errors import PPCInputError
from ppc_flight.aircraft import stevens_lewis as sl
from ppc_flight.aircraft.trim import trim_level, trim_pullup, trim_turn

X_CHECK = np.array([500.0, 0.5, -0.2, -1.0, 1.0, -1.0, 0.7, -0.8, 0.9, 1000.0, 900.0, 10000.0, 90.0])
U_CHECK = np.array([0.9, 20.0, -15.0, -20.0])
XDOT_BOOK = np.array([-75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926,
                      12.62679, 0.9649671, 0.5809759, 342.4439, -266.7707, 248.1241, -58.68999])
NAMES = ("VT", "alpha", "beta", "phi", "theta", "psi", "P", "Q", "R", "north", "east", "h", "pow")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h-ft", type=float, default=0.0, help="altitude of the trim table, ft")
    ap.add_argument("--xcg", type=float, default=0.35, help="cg of the trim table, fraction of chord")
    args = ap.parse_args()

    print("Table 3.5-2 check case (xcg = 0.4): derivative, book value, relative error")
    xdot = sl.derivative(X_CHECK, U_CHECK, xcg=0.4)
    for name, mine, book in zip(NAMES, xdot, XDOT_BOOK):
        print(f"  {name:>6}dot {mine:14.7g} {book:14.7g} {abs(mine - book) / abs(book):9.2e}")

    print(f"\nLevel trims, h = {args.h_ft:g} ft, xcg = {args.xcg:g}")
    print("  VT ft/s  throttle  elevator deg  alpha deg  pow     max|residual|")
    for vt in (130, 150, 200, 250, 300, 350, 400, 502, 600, 700, 800, 900):
        try:
            t = trim_level(float(vt), args.h_ft, xcg=args.xcg)
        except PPCInputError as e:
            print(f"  {vt:7d}  no trim: {str(e).split(': ', 1)[1][:80]}")
            continue
        print(f"  {vt:7d}  {t.u[sl.THROTTLE]:8.4f}  {t.u[sl.ELEVATOR]:12.4f}  "
              f"{np.degrees(t.x[sl.ALPHA]):9.4f}  {t.x[sl.POW]:6.2f}  {np.abs(t.residual).max():9.1e}")

    print("\nBook Table 3.6-3 level trims at 502 ft/s, h = 0 (book: 0.1485/-1.931/0.03936, "
          "0.1385/-0.7588/0.03691, 0.1325/-0.0559/0.03544)")
    for xcg in (0.30, 0.35, 0.38):
        t = trim_level(502.0, 0.0, xcg=xcg)
        print(f"  xcg {xcg:.2f}: throttle {t.u[sl.THROTTLE]:.6f}  elevator {t.u[sl.ELEVATOR]:.6f} deg  "
              f"alpha {t.x[sl.ALPHA]:.7f} rad")

    t = trim_turn(502.0, 0.0, 0.3, xcg=0.35)
    print(f"\nCoordinated turn 0.3 rad/s, 502 ft/s, h = 0, xcg = 0.35: throttle {t.u[0]:.4f}, "
          f"elevator {t.u[1]:.4f}, aileron {t.u[2]:.4f}, rudder {t.u[3]:.4f} deg, "
          f"alpha {t.x[sl.ALPHA]:.5f}, beta {t.x[sl.BETA]:.3e}, phi {t.x[sl.PHI]:.5f} rad")
    t = trim_pullup(502.0, 0.0, 0.3, xcg=0.35)
    print(f"Pull-up 0.3 rad/s, 502 ft/s, h = 0, xcg = 0.35: throttle {t.u[0]:.4f}, "
          f"elevator {t.u[1]:.4f} deg, alpha {np.degrees(t.x[sl.ALPHA]):.4f} deg")

    t = trim_level(502.0, 0.0, xcg=0.35)
    traj = sl.simulate(t.x, np.tile(t.u, (20, 1)), steps_per_control=25, xcg=0.35)
    drift = traj[-1] - t.x
    drift[sl.PN] -= 502.0 * 10.0
    print(f"\n10 s hold of the exact trim (RK4, dt 0.02 s): dVT {drift[sl.VT]:.2e} ft/s, "
          f"dalpha {drift[sl.ALPHA]:.2e} rad, dh {drift[sl.H]:.2e} ft, dnorth {drift[sl.PN]:.2e} ft")
    xb = t.x.copy()
    xb[sl.ALPHA] = xb[sl.THETA] = 0.03691
    xb[sl.POW] = sl.tgear(0.1385)
    traj = sl.simulate(xb, np.tile([0.1385, -0.7588, 0.0, 0.0], (20, 1)), steps_per_control=25)
    print(f"10 s hold of the book's rounded trim: dVT {traj[-1, sl.VT] - 502.0:.4f} ft/s, "
          f"dalpha {traj[-1, sl.ALPHA] - 0.03691:.2e} rad, dh {traj[-1, sl.H]:.4f} ft (phugoid)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
