"""Shared fixtures: validated configs and small envs."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tihdp.config import load_physics, load_task


@pytest.fixture(scope="session")
def physics():
    return load_physics("default")


@pytest.fixture(scope="session")
def paper_task():
    return load_task("paper_2L1M1H_3R")


@pytest.fixture(scope="session")
def tiny_task():
    return load_task("tiny")


@pytest.fixture(scope="session")
def load_script():
    """Import a file of scripts/ as a module: ``load_script("medium_pushing")``."""

    def load(name: str):
        path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
