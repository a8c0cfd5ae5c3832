"""Measure the weight-class calibration tables of docs/physics.md.

Every cell is one scripted straight push (tihdp.sim.calibration): n robots in rows of two abreast behind a disc,
all driving 'forward' for 4 s, on the registered ManiSkill task with the shipped physics (or --physics FILE).
The first table gives how far the disc moved, the second how far the contact forces turned a pushing robot off
its heading. ``--shove`` adds, per mass, the farthest one robot moves the disc with any one command held for 4 s
(turning on the spot or arcing into it from the front or the rear), which must stay below what a straight push
of one robot moves a medium disc.

    python scripts/calibrate_physics.py
    python scripts/calibrate_physics.py --masses 1 7 40 --robots 1 2 4 physics.robot.drive_force_limit=25
    python scripts/calibrate_physics.py --masses 7 --robots 2 --headings 0 10 20 30 40 --shove
"""

from __future__ import annotations

import argparse
import json

from tihdp.config import load_physics
from tihdp.sim.calibration import calibration_table, worst_shove


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--physics", default="default", help="shipped name or YAML path")
    parser.add_argument("--masses", type=float, nargs="+", default=[1, 3, 5, 6, 7, 8, 10, 15, 20, 40])
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--headings", type=float, nargs="+", default=[0.0, 45.0], help="push directions, degrees")
    parser.add_argument("--shove", action="store_true", help="also one robot's worst shove of each mass")
    parser.add_argument("overrides", nargs="*", help="physics.<field>=<value>")
    args = parser.parse_args()
    overrides = {}
    for item in args.overrides:
        key, _, value = item.partition("=")
        overrides[key.removeprefix("physics.")] = json.loads(value)
    physics = load_physics(args.physics, **overrides)
    rows = calibration_table(physics, args.masses, args.robots, args.headings)
    cols = [(n, h) for n in args.robots for h in args.headings]
    head = "| disc mass | " + " | ".join(f"{n} robot{'s' if n > 1 else ''} @{h:g}°" for n, h in cols) + " |"
    for title, key, cell in (("Disc displacement in 4 s", "moved", "{:.2f} m"),
                             ("Largest change of a pushing robot's heading in 4 s", "turned", "{:.0f}°")):
        print(f"{title}:\n{head}\n" + "|---" * (len(cols) + 1) + "|")
        for m in args.masses:
            cells = {(r["robots"], r["heading"]): r[key] for r in rows if r["mass"] == m}
            print(f"| {m:g} kg | " + " | ".join(cell.format(cells[c]) for c in cols) + " |")
        print()
    if args.shove:
        print("One robot's worst shove in 4 s (any one command, front or rear against the disc):\n"
              "| disc mass | farthest | command | side offset | heading |\n|---|---|---|---|---|")
        for m in args.masses:
            s = worst_shove(physics, m)
            print(f"| {m:g} kg | {s['farthest']:.3f} m | {s['command']} | {s['offset']:+.1f} m | {s['heading']:g}° |")


if __name__ == "__main__":
    main()
