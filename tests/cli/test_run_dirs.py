"""Default run folders: jobs started in the same second must not share one."""

from __future__ import annotations

import re
from datetime import datetime, timedelta

import pytest
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from tihdp.cli import export
from tihdp.paths import config_dir

NOW = re.compile(r"\$\{now:([^}]*)\}")


def _templates() -> list:
    out = []
    for name in ("train", "eval"):
        hydra = OmegaConf.to_container(OmegaConf.load(config_dir() / f"{name}.yaml"))["hydra"]
        out += [pytest.param(f"{name} run.dir", hydra["run"]["dir"], id=f"{name}-run"),
                pytest.param(f"{name} sweep.dir", hydra["sweep"]["dir"], id=f"{name}-sweep")]
    export.register()
    node = OmegaConf.to_container(ConfigStore.instance().load("export.yaml").node)
    return out + [pytest.param("export run.dir", node["hydra"]["run"]["dir"], id="export-run")]


@pytest.mark.parametrize("where, template", _templates())
def test_jobs_started_in_the_same_second_get_their_own_folder(where, template):
    # a folder named to the second was shared: two evaluations started together wrote one eval.json, and a
    # resumed training removed the fresh folder that another job, started with it, was about to log to
    patterns = NOW.findall(template)
    assert patterns, f"{where}: {template} is not named by the time"
    t = datetime(2026, 12, 25, 10, 0, 0, 1000)
    names = {"".join(t2.strftime(p) for p in patterns) for t2 in (t, t + timedelta(milliseconds=3))}
    assert len(names) == 2, f"{where}: {template} names jobs 3 ms apart alike"
