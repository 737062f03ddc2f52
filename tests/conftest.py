"""Shared fixtures: the controllers are built once per session."""

from __future__ import annotations

import shutil

import pytest

from k2gen.native.build import build_shared


@pytest.fixture(scope="session", autouse=True)
def _built_libraries() -> None:
    for prefix in ("k2_ampc", "k2_ampc_f32"):
        build_shared(prefix)


def need_tool(name: str) -> None:
    """Skip with a clear reason when a Debian tool is missing (CI installs them all)."""
    if shutil.which(name) is None:
        pytest.skip(f"{name} is not installed (make tools / apt-get install {name})")
