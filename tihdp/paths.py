"""Locations of the files that ship with the package (configs, scenarios, robot assets).

They are resolved through the package, never through the current directory. An installed tihdp (``pip install
.``, editable or not) carries the source tree's ``conf/``, ``tasks/`` and ``assets/`` as the packages
``tihdp.configs``, ``tihdp.configs.task`` and ``tihdp.assets`` (see pyproject.toml). When ``tihdp`` is imported
straight from a source checkout (``python -m pytest`` in the repository), the folders beside the package
directory are used instead.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def _locate(package: str, source_folder: str) -> Path:
    # the data folders are namespace packages (no __init__.py): take their location from the import system
    try:
        spec = importlib.util.find_spec(package)
    except ModuleNotFoundError:
        spec = None
    for location in (spec.submodule_search_locations or []) if spec else []:
        if Path(location).is_dir():
            return Path(location)
    path = _SOURCE_ROOT / source_folder
    if path.is_dir():
        return path
    raise FileNotFoundError(f"tihdp is installed without its data: neither package {package} nor {path} exists")


def config_dir() -> Path:
    """Folder of the primary Hydra configs (``conf/`` in the source tree)."""
    return _locate("tihdp.configs", "conf")


def task_dir() -> Path:
    """Folder of the shipped scenario files, the Hydra group ``task`` (``tasks/`` in the source tree)."""
    return _locate("tihdp.configs.task", "tasks")


def asset_path(*parts: str) -> Path:
    """Path of a shipped asset, e.g. ``asset_path("urdf", "turtlebot3_waffle_pi.urdf")``."""
    path = _locate("tihdp.assets", "assets").joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"asset not found: {path}")
    return path
