"""k2_cmpc: constrained horizon MPC behind the valve bank, its QP solved on the ECU.

The front end of k2_ampc (:mod:`k2gen.controllers.front_end`: guards, the valve bank, the
normalized-gradient correction, the output bias and the prediction through the delay)
feeds the QP of :mod:`k2gen.controllers.qp_stage` every sample. The QP is solved exactly by
at most a fixed number of steps of a dual active-set method
(:mod:`k2gen.symbolic.dual_active_set`), ended as soon as the QP is solved; when they run out,
status bit QP_INCOMPLETE says so. In C the step is three CasADi functions: ``prepare``
(front end, QP, the solver's start), ``iterate`` (one solver step, called in a loop up to
that number of times) and ``finish`` (first move, state).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca

from k2gen.actuator.model import HammersteinModel, Limits
from k2gen.controllers import qp_stage
from k2gen.controllers.assemble import assemble
from k2gen.controllers.front_end import FrontEnd, FrontEndResult
from k2gen.controllers.law import LawResult, Prepared
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, StatusBit
from k2gen.symbolic.qp import Horizons

SUMMARY = (
    "Constrained horizon MPC (docs/requirements.md §5.1) behind the valve bank of k2_ampc: "
    "the bank picks "
    "the base model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain, an output bias gives the "
    "integral action and the pressure is predicted through the delay; then every sample "
    "the condensed QP over Hp = {hp}, Hc = {hc} with current range, slew-rate and soft "
    "overshoot constraints puts the predicted pressure on a first-order reference "
    "trajectory, solved exactly by at most {n} steps of a dual active-set method "
    "(QP_INCOMPLETE says when that was not enough). The overshoot ceiling is a "
    "constraint on the predicted pressure. "
    "docs/robustness.md has the campaign that chose this design."
)



@dataclass(frozen=True)
class QpLaw:
    """The condensed QP over ``horizons`` every sample, its first move sent."""

    limits: Limits
    horizons: Horizons = qp_stage.DEFAULT_HORIZONS
    real: str = "double"
    fields: tuple[CalibField, ...] = field(default_factory=qp_stage.law_fields)
    state: tuple[Signal, ...] = ()
    outputs: tuple[Signal, ...] = ()
    outputs_from_state: tuple[tuple[str, str], ...] = ()
    status_bits: tuple[StatusBit, ...] = qp_stage.STATUS_BITS
    n_iter: int = qp_stage.N_ITERATIONS

    @property
    def summary(self) -> str:
        """The header's paragraph."""
        return SUMMARY.format(hp=self.horizons.hp, hc=self.horizons.hc, n=self.n_iter)

    def initial_state(self, c: dict[str, ca.SX]) -> list:
        """No state of its own."""
        return []

    def prepare(self, fe: FrontEndResult, c: dict[str, ca.SX], x_law: list[ca.SX]
                ) -> Prepared:
        """The QP from the predicted state and the solver's start."""
        return qp_stage.solver_start(fe, c, self.horizons, self.limits, self.real)

    def iteration(self, name: str, prepared: Prepared, real: str) -> ca.Function:
        """One dual active-set step."""
        return qp_stage.iteration(name, prepared, real)

    def finish(self, carry: ca.SX, it: ca.SX, c: dict[str, ca.SX], calib_ok: ca.SX,
               x_law: list[ca.SX], u_hold_ma: ca.SX) -> LawResult:
        """The first move of the solution."""
        solver_ok, u, incomplete = qp_stage.applied_move(it, carry, u_hold_ma,
                                                         self.limits.u_max_ma, self.real)
        return LawResult(u, solver_ok, flags=qp_stage.INCOMPLETE_FLAG * incomplete)


def make_spec(prefix: str = "k2_cmpc", real: str = "double", horizons: Horizons | None = None,
              limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of k2_cmpc (``real="float"``: its twin) for the given horizons.

    ``bases`` are the base models of the valve bank (by default the thesis's two).
    """
    front = FrontEnd.create(limits, qp_stage.ESTIMATOR.key, bases)
    law = QpLaw(front.limits, horizons or qp_stage.DEFAULT_HORIZONS, real)
    return assemble(front, law, prefix, real)
