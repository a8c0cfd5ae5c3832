"""A checkpoint whose actor weights come from one run and its observation normaliser's statistics from another.

    python scripts/mix_normalizer.py runs/tune/joint/model_50.pt --statistics runs/tune/start/model_300.pt \
        --layer lo -o runs/mix/joint50_startstats.pt
    python scripts/swap_layers.py runs/mix/joint50_startstats.pt ... --controllers oracle/learned

rsl-rl normalises each actor's input with running statistics (``obs_normalizer.*``: mean, variance, count) that
move with every rollout, so a layer whose weights did not change still acts differently once its rollouts come
from elsewhere. Crossing the weights of one checkpoint with the statistics of another separates the two
(docs/tuning.md, items 38 and 50). The output is the first checkpoint with the chosen layer's actor
``obs_normalizer.*`` entries taken from ``--statistics``; both must hold actors of the same shapes. Its saved
config stays the first checkpoint's, so it evaluates under that run's task, physics and method. Written
atomically; a bad input stops with a one-line error and writes nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from tihdp.cli.train import find_checkpoint
from tihdp.config.validate import ConfigError

PREFIX = "obs_normalizer."


def mix(weights: dict, statistics: dict, layer: str) -> dict:
    """``weights`` (a loaded checkpoint) with ``layer``'s actor normaliser entries from ``statistics``.

    Raises:
        ValueError: ``layer`` is not a layer of both, its actor has no normaliser, or the two actors' entries
            differ in name or shape (naming the first that does).
    """
    for name, state in (("weights", weights), ("statistics", statistics)):
        if layer not in state:
            raise ValueError(f"--layer: the {name} checkpoint has no layer {layer!r} (it has hi and lo)")
    own, other = weights[layer]["actor_state_dict"], statistics[layer]["actor_state_dict"]
    keys = [k for k in own if k.startswith(PREFIX)]
    if not keys:
        raise ValueError(f"--layer: the {layer} actor has no observation normaliser (network.obs_normalization=false)")
    for key in own:
        if key not in other or tuple(own[key].shape) != tuple(other[key].shape):
            got = tuple(other[key].shape) if key in other else "missing"
            raise ValueError(f"--statistics: {layer} actor entry {key} is {got} there, {tuple(own[key].shape)} in the "
                             f"weights checkpoint: the two actors differ")
    mixed = dict(weights)
    mixed[layer] = dict(weights[layer])
    mixed[layer]["actor_state_dict"] = {k: (other[k] if k in keys else v).clone() for k, v in own.items()}
    return mixed


def _load(value: str, field: str) -> dict:
    path = find_checkpoint(value, field)
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # torch.load raises pickle's, zipfile's or its own errors for a file that is not one
        raise ValueError(f"{field}: {path} is not a checkpoint ({type(error).__name__})") from None
    if not isinstance(state, dict) or "lo" not in state:
        raise ValueError(f"{field}: {path} is not a tihdp-train checkpoint (no layers in it)")
    return state


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", help="checkpoint (or run directory) whose weights, critics and config are kept")
    parser.add_argument("--statistics", required=True, help="checkpoint (or run directory) whose normaliser is used")
    parser.add_argument("--layer", choices=("hi", "lo"), default="lo", help="whose actor normaliser (default lo)")
    parser.add_argument("-o", "--out", required=True, help="the checkpoint to write (.pt)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        if out.suffix != ".pt":
            raise ValueError(f"--out: must end in .pt (got {out})")
        sources = (("weights", args.weights), ("--statistics", args.statistics))
        mixed = mix(*[_load(value, field) for field, value in sources], args.layer)
    except (ConfigError, ValueError) as error:
        sys.exit(f"error: {error}")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    torch.save(mixed, tmp)
    tmp.replace(out)
    print(f"wrote {out}: the {args.layer} actor of {args.weights} with the normaliser statistics of "
          f"{args.statistics}")


if __name__ == "__main__":
    main()
