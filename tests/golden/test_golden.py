"""Regenerated output equals generated/, and today's closed loop equals the stored one.

A deliberate numerical change is reviewed by regenerating the stored trajectories:
``K2GEN_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/golden`` and committing the .npz.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Plant
from k2gen.codegen.write import all_files, diff_dirs, write_tree
from k2gen.controllers import catalogue
from k2gen.native.build import GENERATED_DIR
from k2gen.native.ffi import CController
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import stairs, step, step_sequence
from k2gen.sil.suite import PERTURBED

DATA = Path(__file__).parent / "data"
RUNS = {
    "single_step50": (SINGLE_MODEL, None, step(0.5)),
    "three_region_stairs": (THREE_REGION_MODEL, None, stairs()),
    "single_perturbed_steps": (SINGLE_MODEL, PERTURBED, step_sequence()),
}


def test_regenerated_output_equals_generated() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        write_tree(Path(tmp), all_files(catalogue.prefixes()))
        assert diff_dirs(Path(tmp), GENERATED_DIR) == []


def test_codegen_is_deterministic_within_a_process() -> None:
    prefixes = catalogue.prefixes()
    assert all_files(prefixes) == all_files(prefixes)


@pytest.mark.parametrize("prefix", catalogue.prefixes())
@pytest.mark.parametrize("name", sorted(RUNS))
def test_closed_loop_equals_stored_trajectory(prefix: str, name: str) -> None:
    model, pert, scenario = RUNS[name]
    plant = Plant(model, pert) if pert else Plant(model)
    traj = run_closed_loop(CController(prefix), plant, scenario)
    path = DATA / f"{prefix}_{name}.npz"
    if os.environ.get("K2GEN_UPDATE_GOLDEN") == "1":
        DATA.mkdir(exist_ok=True)
        np.savez_compressed(path, u_ma=traj.u_ma, p_bar=traj.p_bar, status=traj.status)
    stored = np.load(path)
    assert stored["u_ma"].tobytes() == traj.u_ma.tobytes()
    assert stored["p_bar"].tobytes() == traj.p_bar.tobytes()
    assert stored["status"].tobytes() == traj.status.tobytes()
