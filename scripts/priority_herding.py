"""How often the dynamic task-priority layer (eqs 2-6) puts robots on a shared target under random pi_hi bits.

An untrained pi_hi samples every bit with p = 0.5. This drives the priority layer alone (no physics) with such bits
for 3 robots and 4 objects, each robot seeing a fixed random set of K = 3 of them, and prints per setting how often
a robot's target l* changes and in how many steps two or more robots share a target:

    python scripts/priority_herding.py                 # p(alpha) = p(beta) = 0.5 and 0.1, with and without com
    python scripts/priority_herding.py --signal-p 0.5 0.2 0.05 --envs 2048
    python scripts/priority_herding.py --signal-p 0.1 --k-phi 0.1 0.3 0.6   # eq 4's time constant (Table II: 0.1)

With independent uniform targets, 3 robots share one in 1 - 4*3*2/4**3 = 62.5 % of steps.
"""

from __future__ import annotations

import argparse

import torch

from tihdp.priority.dynamic_priority import DynamicTaskPriority


def herding(signal_p: float, communicate: bool, envs: int, steps: int, robots: int = 3, objects: int = 4,
            k: int = 3, k_phi: float = 0.1, seed: int = 0) -> tuple[float, float]:
    """(target switches per robot per 100 steps, fraction of steps with a shared target)."""
    g = torch.Generator().manual_seed(seed)
    layer = DynamicTaskPriority(envs, robots, objects, k_phi=k_phi, communicate=communicate)
    ids = torch.stack([torch.randperm(objects, generator=g)[:k] for _ in range(envs * robots)]).view(envs, robots, k)
    mask = torch.ones(envs, robots, k, dtype=torch.bool)
    done = torch.zeros(envs, objects, dtype=torch.bool)
    prev, switches, shared = None, 0.0, 0.0
    for _ in range(steps):
        c = torch.where(torch.rand(envs, robots, k, generator=g) < 0.5, 1.0, -1.0)
        alpha = (torch.rand(envs, robots, generator=g) < signal_p).float()
        beta = (torch.rand(envs, robots, generator=g) < signal_p).float()
        _, target = layer.step(c, ids, mask, alpha, beta, done)
        if prev is not None:
            switches += (target != prev).float().mean().item()
        ordered = target.sort(-1).values
        shared += (ordered[:, 1:] == ordered[:, :-1]).any(-1).float().mean().item()
        prev = target.clone()
    return 100.0 * switches / (steps - 1), shared / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--signal-p", type=float, nargs="+", default=[0.5, 0.1], help="p(alpha = 1) = p(beta = 1)")
    parser.add_argument("--envs", type=int, default=512)
    parser.add_argument("--steps", type=int, default=400, help="control steps (an episode of Table I)")
    parser.add_argument("--k-phi", type=float, nargs="+", default=[0.1], help="k_phi of eq 4 (Table II: 0.1)")
    args = parser.parse_args()
    print("| k_phi | p(alpha) = p(beta) | communication | l* switches per robot per 100 steps | "
          "steps with a shared target |")
    print("|---|---|---|---|---|")
    for k_phi in args.k_phi:
        for p in args.signal_p:
            for com in (False, True):
                sw, sh = herding(p, com, args.envs, args.steps, k_phi=k_phi)
                print(f"| {k_phi:g} | {p:g} | {'on' if com else 'off'} | {sw:.1f} | {sh:.2f} |")


if __name__ == "__main__":
    main()
