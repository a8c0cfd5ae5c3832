"""``tihdp-export``: a trained checkpoint as ONNX + TorchScript models and ``metadata.json`` for ``tihdp-deploy``.

    tihdp-export checkpoint=runs/train/paper_2L1M1H_3R/tihdp/<run>             # -> <run>/exported/
    tihdp-export checkpoint=runs/train/.../model_450.pt out=/media/usb/tihdp_policy
    tihdp-export checkpoint=pretrained                                          # -> runs/export/pretrained/tihdp/seed0

``checkpoint=`` takes what ``tihdp-eval`` takes (a ``model_<it>.pt``, a run directory, whose newest checkpoint
is used, or a shipped ``pretrained[/<method>[/seed<s>]]`` policy). The folder is written under a temporary name
and renamed when complete; an earlier export in the same place is replaced. Bad input prints one ``error:`` line
naming the field, exits with status 2 and writes nothing. Field reference and the runtime: docs/deploy.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig

from tihdp.cli.common import _discard_fresh_run_dir, one_line_errors, top_level
from tihdp.config.validate import ConfigError


@dataclass
class ExportConfig:
    """``tihdp-export``'s keys."""

    checkpoint: Any = None
    """A ``model_<it>.pt`` or a training run directory (required)."""
    out: Any = None
    """Destination folder; default ``<checkpoint's run dir>/exported`` (``runs/export/pretrained/...`` for a shipped
    policy)."""


def register() -> None:
    """The primary config ``export`` (no YAML file needed): the keys above, Hydra quiet, no run-dir files."""
    ConfigStore.instance().store(name="export", node={
        "defaults": ["_self_", {"override hydra/job_logging": "disabled"},
                     {"override hydra/hydra_logging": "disabled"}],
        "checkpoint": None, "out": None,
        "hydra": {"run": {"dir": "runs/export/${now:%Y-%m-%d_%H-%M-%S-%f}"}, "output_subdir": None,
                  "job": {"chdir": False}},
    })


def parse(cfg: DictConfig) -> tuple[Path, Path]:
    """The checkpoint file and the destination folder (ConfigError naming the field otherwise)."""
    from tihdp.learn.checkpoint import find_checkpoint
    from tihdp.pretrained import ROOT as PRETRAINED_ROOT
    from tihdp.pretrained import is_pretrained

    top = top_level(cfg, (), ("checkpoint", "out"))
    run = ExportConfig(**top)
    if run.checkpoint in (None, ""):
        raise ConfigError("checkpoint", "is required: a model_<iteration>.pt or a training run directory")
    path = find_checkpoint(str(run.checkpoint), "checkpoint")
    if run.out not in (None, ""):
        return path, Path(str(run.out)).expanduser()
    if is_pretrained(str(run.checkpoint)):  # a shipped policy has no run dir: do not write into the package
        name = "/".join(path.relative_to(PRETRAINED_ROOT).parent.parts)
        return path, Path("runs", "export", "pretrained", name)
    return path, path.parent / "exported"


@hydra.main(config_path=None, config_name="export", version_base="1.3")
@one_line_errors
def _main(cfg: DictConfig) -> None:
    checkpoint, out = parse(cfg)
    from tihdp.export.exporter import export_checkpoint

    try:
        meta = export_checkpoint(checkpoint, out)
    finally:
        _discard_fresh_run_dir()  # Hydra's run dir holds nothing here; the export folder records everything
    models = ", ".join(f"{name}.onnx/.pt" for name in meta["models"])
    print(f"exported {meta['method']['name']} (iteration {meta['source']['iteration']}) from {checkpoint} -> "
          f"{out}: {models}, metadata.json")


def main() -> None:
    """Console entry point: the command line is checked before Hydra runs it."""
    from tihdp.cli.preflight import check_command_line

    register()
    check_command_line("export", parse)
    _main()


if __name__ == "__main__":
    main()
