"""pyproject.toml names every package under the source roots, each at its folder, so a wheel or an
editable install holds exactly the tree that the tests and the import graph read."""

from __future__ import annotations

import tomllib

from tests.test_imports import REPO, ROOTS


def test_the_wheel_lists_every_package_under_the_roots_at_its_folder() -> None:
    setuptools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setuptools["package-dir"] == ROOTS
    found = set()
    for root, folder in ROOTS.items():
        for init in (REPO / folder).rglob("__init__.py"):
            if "build" in init.relative_to(REPO).parts:  # pip's copy when a test builds the client
                continue
            found.add(".".join((root, *init.parent.relative_to(REPO / folder).parts)))
    assert sorted(setuptools["packages"]) == sorted(found)


def test_the_client_wheel_builds_from_its_own_root() -> None:
    client = tomllib.loads((REPO / "client" / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert client["packages"] == ["facing.client"]
    assert (REPO / "client" / client["package-dir"]["facing.client"]) == (REPO / ROOTS["facing.client"])
