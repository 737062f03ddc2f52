"""The symbolic formulation against an independent implementation, and the bench baseline
against the generated C: the same law to ~1e-9."""

from __future__ import annotations

import subprocess

import cffi
import numpy as np
import pytest

from k2gen.actuator.model import SINGLE_MODEL, THREE_REGION_MODEL
from k2gen.actuator.plant import Plant
from k2gen.controllers.reference import ReferenceController
from k2gen.native.build import BUILD_DIR, COMMON_FLAGS, GENERATED_DIR, SHARED_FLAGS, compiler
from k2gen.sil.loop import run_closed_loop
from k2gen.sil.scenarios import stairs, step, step_sequence
from k2gen.sil.suite import PERTURBED
from k2gen.studies.bench import HARNESS_DIR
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


@pytest.fixture(scope="module")
def baseline():
    prefix = "k2_ampc"
    out = BUILD_DIR / "baseline" / "libk2_ampc_baseline.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([compiler(), *COMMON_FLAGS, *SHARED_FLAGS, f"-I{GENERATED_DIR / prefix}",
                    f"-DK2B_PREFIX={prefix}", "-DK2B_PREFIX_UPPER=K2_AMPC",
                    '-DK2B_HEADER="k2_ampc.h"', str(GENERATED_DIR / prefix / "k2_ampc.c"),
                    str(HARNESS_DIR / "k2_ampc_baseline.c"), "-o", str(out), "-lm"],
                   check=True, capture_output=True)
    ffi = cffi.FFI()
    ffi.cdef((GENERATED_DIR / prefix / "k2_ampc.cdef").read_text())
    ffi.cdef("void k2_ampc_baseline_step(k2_ampc_state *s, const k2_ampc_calib *c, "
             "double p_meas, double p_ref, k2_ampc_out *out);")
    return ffi, ffi.dlopen(str(out))


@pytest.mark.parametrize("model,pert,scenario", CASES)
def test_bench_baseline_is_the_same_law(baseline, model, pert, scenario) -> None:
    ffi, lib = baseline
    traj = _recorded(model, pert, scenario)
    state = ffi.new("k2_ampc_state *")
    out = ffi.new("k2_ampc_out *")
    lib.k2_ampc_init(state, ffi.NULL)
    u = []
    for pm, r in zip(traj.p_meas_bar, traj.r_bar, strict=True):
        lib.k2_ampc_baseline_step(state, ffi.addressof(lib.k2_ampc_calib_default), pm, r, out)
        u.append(out.u)
    assert np.max(np.abs(np.array(u) - traj.u_ma)) <= 1e-9 * SINGLE_MODEL.limits.u_max_ma
