"""The symbolic formulation against an independent implementation, and the bench baselines
(one per estimator) against the generated C: the same law to ~1e-9."""

from __future__ import annotations

import subprocess

import cffi
import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers import catalogue
from k2gen.controllers.reference import ReferenceController
from k2gen.native.build import (
    BUILD_DIR,
    COMMON_FLAGS,
    GENERATED_DIR,
    SHARED_FLAGS,
    baseline_defines,
    baseline_source,
    compiler,
)
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import stairs, step, step_sequence
from k2gen.sil.suite import PERTURBED
from tests.equivalence.independent_ampc import IndependentAmpc

CASES = [(SINGLE_MODEL, None, step(0.5)), (THREE_REGION_MODEL, None, stairs()),
         (SINGLE_MODEL, PERTURBED, step_sequence())]


def _recorded(model, pert, scenario):
    plant = Plant(model, pert) if pert else Plant(model)
    return run_closed_loop(ReferenceController("k2_ampc"), plant, scenario)


@pytest.mark.parametrize("model,pert,scenario", CASES)
def test_independent_implementation_agrees(model, pert, scenario) -> None:
    traj = _recorded(model, pert, scenario)
    ind = IndependentAmpc(ReferenceController("k2_ampc").calibration)
    u = np.array([ind.step(pm, r)[0] for pm, r in zip(traj.p_meas_bar, traj.r_bar,
                                                        strict=True)])
    assert np.max(np.abs(u - traj.u_ma)) <= 1e-9 * SINGLE_MODEL.limits.u_max_ma


BASELINE_LAWS = [p for p in catalogue.prefixes("double")
                 if catalogue.controller(p).architecture.hand_written is not None]


def _baseline(prefix: str):
    out = BUILD_DIR / "baseline" / f"lib{prefix}_baseline.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([compiler(), *COMMON_FLAGS, *SHARED_FLAGS, f"-I{GENERATED_DIR / prefix}",
                    *baseline_defines(prefix), str(GENERATED_DIR / prefix / f"{prefix}.c"),
                    str(GENERATED_DIR / prefix / f"{prefix}_calib.c"), str(baseline_source()),
                    "-o", str(out), "-lm"],
                   check=True, capture_output=True)
    ffi = cffi.FFI()
    ffi.cdef((GENERATED_DIR / prefix / f"{prefix}.cdef").read_text())
    ffi.cdef(f"void {prefix}_baseline_step({prefix}_state *s, const {prefix}_calib *c, "
             f"double p_meas, double p_ref, {prefix}_out *out);")
    return ffi, ffi.dlopen(str(out))


@pytest.mark.parametrize("prefix", BASELINE_LAWS)
@pytest.mark.parametrize("model,pert,scenario", CASES)
def test_bench_baseline_is_the_same_law(prefix, model, pert, scenario) -> None:
    ffi, lib = _baseline(prefix)
    plant = Plant(model, pert) if pert else Plant(model)
    traj = run_closed_loop(ReferenceController(prefix), plant, scenario)
    state = ffi.new(f"{prefix}_state *")
    out = ffi.new(f"{prefix}_out *")
    getattr(lib, f"{prefix}_init")(state, ffi.NULL)
    step = getattr(lib, f"{prefix}_baseline_step")
    calib = ffi.addressof(lib, f"{prefix}_calib_default")
    u = []
    for pm, r in zip(traj.p_meas_bar, traj.r_bar, strict=True):
        step(state, calib, pm, r, out)
        u.append(out.u)
    assert np.max(np.abs(np.array(u) - traj.u_ma)) <= 1e-9 * SINGLE_MODEL.limits.u_max_ma
