"""Package list for setuptools: the ``tihdp`` tree plus the data folders mapped in pyproject.toml."""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["tihdp", "tihdp.*"]) + ["tihdp.configs", "tihdp.configs.task", "tihdp.assets"])
