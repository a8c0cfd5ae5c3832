"""Shared fixtures: validated configs and small envs."""

from __future__ import annotations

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
