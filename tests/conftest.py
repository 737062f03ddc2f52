"""Shared fixtures and the two test tiers.

The controllers are built once per session. ``make test`` runs ``-m "not slow"``: each sweep
over the controllers keeps one controller per architecture and real type there
(:func:`sample_prefixes`); ``make check`` runs the rest too (:func:`tiered` marks them slow).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable

import pytest

from k2gen.controllers import catalogue
from k2gen.native.build import build_shared


@pytest.fixture(scope="session", autouse=True)
def _built_libraries() -> None:
    for prefix in ("k2_ampc", "k2_ampc_f32"):
        build_shared(prefix)


def need_tool(name: str) -> None:
    """Skip with a clear reason when a Debian tool is missing (CI installs them all)."""
    if shutil.which(name) is None:
        pytest.skip(f"{name} is not installed (make tools / apt-get install {name})")


def architecture(prefix: str) -> str:
    """The law ``prefix`` is built with: its builder's module (``ampc``, ``cmpc``, ...)."""
    builder = catalogue.controller(prefix).architecture.builder
    module = builder.split(":")[0] if isinstance(builder, str) else builder.__module__
    return module.rsplit(".", 1)[-1]


def sample_prefixes(prefixes: Iterable[str] | None = None) -> list[str]:
    """The first of ``prefixes`` (sorted; all controllers by default) of each architecture
    and C real type: ``k2_ampc`` and ``k2_ampc_f32`` stand for the adaptive MPC family."""
    first: dict[tuple[str, str], str] = {}
    for prefix in sorted(catalogue.prefixes() if prefixes is None else prefixes):
        first.setdefault((architecture(prefix), catalogue.controller(prefix).real), prefix)
    return sorted(first.values())


def tiered(prefixes: Iterable[str], sample: Iterable[str] | None = None) -> list:
    """``prefixes`` as pytest parameters: the sample (by default :func:`sample_prefixes`)
    runs in every tier, every other one is marked ``slow`` (``make check`` only)."""
    prefixes = list(prefixes)
    keep = set(sample_prefixes(prefixes) if sample is None else sample)
    return [p if p in keep else pytest.param(p, marks=pytest.mark.slow) for p in prefixes]
