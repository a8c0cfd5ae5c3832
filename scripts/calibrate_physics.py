"""Measure the weight-class calibration table of docs/physics.md.

Every cell is one scripted straight push (tihdp.sim.calibration): n robots in rows of two abreast behind a disc,
all driving 'forward' for 4 s, on the registered ManiSkill task with the shipped physics (or --physics FILE).

    python scripts/calibrate_physics.py
    python scripts/calibrate_physics.py --masses 1 7 40 --robots 1 2 4 physics.robot.drive_force_limit=25
"""

from __future__ import annotations

import argparse
import json

from tihdp.config import load_physics
from tihdp.sim.calibration import calibration_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--physics", default="default", help="shipped name or YAML path")
    parser.add_argument("--masses", type=float, nargs="+", default=[1, 3, 5, 6, 7, 8, 10, 15, 20, 40])
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--headings", type=float, nargs="+", default=[0.0, 45.0], help="push directions, degrees")
    parser.add_argument("overrides", nargs="*", help="physics.<field>=<value>")
    args = parser.parse_args()
    overrides = {}
    for item in args.overrides:
        key, _, value = item.partition("=")
        overrides[key.removeprefix("physics.")] = json.loads(value)
    physics = load_physics(args.physics, **overrides)
    rows = calibration_table(physics, args.masses, args.robots, args.headings)
    cols = [(n, h) for n in args.robots for h in args.headings]
    print("| disc mass | " + " | ".join(f"{n} robot{'s' if n > 1 else ''} @{h:g}°" for n, h in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for m in args.masses:
        cells = {(r["robots"], r["heading"]): r["moved"] for r in rows if r["mass"] == m}
        print(f"| {m:g} kg | " + " | ".join(f"{cells[c]:.2f} m" for c in cols) + " |")


if __name__ == "__main__":
    main()
