"""The wheel's contents: every subpackage and data folder is declared in pyproject.toml."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _declared() -> tuple[list[str], dict[str, str]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return config["packages"], config["package-dir"]


def test_every_subpackage_of_the_tree_is_declared():
    packages, _ = _declared()
    on_disk = {
        ".".join(("retarget",) + init.parent.relative_to(ROOT / "retarget").parts)
        for init in (ROOT / "retarget").rglob("__init__.py")
    }
    assert on_disk - set(packages) == set()


def test_data_folders_are_regular_packages_so_resources_finds_a_real_folder():
    _, package_dir = _declared()
    for package in ("retarget._skeletons", "retarget._samples", "retarget_cli"):
        assert (ROOT / package_dir[package] / "__init__.py").is_file(), package
