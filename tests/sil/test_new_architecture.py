"""A new architecture is one module and one catalogue entry (issue 23).

This file is that module: a saturated proportional law on the shared front end, added to the
catalogue for the duration of the test. Codegen, the host build and a closed-loop SIL run then
take it like any shipped controller, with no other file of the repository touched, and before
any budget of it has been measured.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from k2gen.codegen.write import all_files, write_tree
from k2gen.controllers import catalogue
from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.law import LawResult
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, StatusBit
from k2gen.native.ffi import CController
from k2gen.sil.scenarios import step
from k2gen.sil.suite import PLANT_CASES, Generated, run_sil_suite
from k2gen.symbolic.logic import clamp

NAME = "k2_plaw"


@dataclass(frozen=True)
class SaturatedPLaw:
    """``u = clamp(u_ff + kp (r - p_pred), 0, U_max)`` on the front end's prediction."""

    u_max_ma: float
    summary: str = "A saturated proportional law on the predicted pressure (a test's law)."
    fields: tuple[CalibField, ...] = (
        CalibField("kp_ma_per_bar", 300.0, 0.0, 1000.0, "mA/bar", "proportional gain"),
        CalibField("u_ff_ma", 500.0, 0.0, 1000.0, "mA", "feed-forward current"),
    )
    state: tuple[Signal, ...] = ()
    outputs: tuple[Signal, ...] = (Signal("p_pred", "bar", "pressure the law acts on"),)
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    status_bits: tuple[StatusBit, ...] = ()

    def initial_state(self, c: dict[str, ca.SX]) -> list:
        return []

    def move(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]) -> LawResult:
        u = c["u_ff_ma"] + c["kp_ma_per_bar"] * (fe.r_bar - fe.pred.p_bar)
        return LawResult(clamp(u, 0.0, self.u_max_ma), outputs=[fe.pred.p_bar])


def make_spec(prefix: str = NAME, real: str = "double", limits=None, bases=None
              ) -> ControllerSpec:
    front = FrontEnd.create(limits, "ng", bases)
    return assemble(front, SaturatedPLaw(front.limits.u_max_ma), prefix, real)


ENTRY = catalogue.Architecture(NAME, "saturated P law (a test's throw-away)", make_spec,
                               "docs/architecture.md", shipped=False)


def test_a_new_entry_is_generated_built_and_run_in_closed_loop(tmp_path: Path) -> None:
    generated = tmp_path / "generated"
    with catalogue.temporary_entry(ENTRY):
        assert NAME in catalogue.prefixes() and f"{NAME}_f32" in catalogue.prefixes("float")
        write_tree(generated, all_files(list(ENTRY.prefixes)))
        guide = (generated / "README.md").read_text()
        assert "not measured yet" in guide  # no budget yet, and codegen works
        header = (generated / f"{NAME}_f32" / f"{NAME}_f32.h").read_text()
        assert f"typedef float {NAME}_f32_real;" in header
        ctrl = CController(NAME, generated_dir=generated)
        u_ma, status = ctrl.step(0.0, 10.0)
        assert status == 0 and 0.0 < u_ma <= ctrl.spec.limits.u_max_ma
        result = run_sil_suite(NAME, scenarios=[step(0.5)], plant_cases=PLANT_CASES[:1],
                               generated=Generated(generated))
    assert NAME not in catalogue.prefixes()
    assert all(result.bit_exact.values()) and len(result.bit_exact) == 1
    assert max(result.f32_max_dw_ma.values()) < 1.0
    (row,) = result.step_rows
    assert np.isfinite(row.metrics.rise_ms) and row.controller == NAME
    assert "| k2_plaw | single | 50 |" in result.report_md
    assert "–" in result.report_md  # no thesis counterpart: no thesis figures
