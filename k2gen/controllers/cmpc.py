"""k2_cmpc: constrained horizon MPC behind the valve bank, its QP solved on the ECU (SPEC 5.1).

The front end of k2_ampc (:mod:`k2gen.controllers.front_end`: guards, the valve bank, the
normalized-gradient correction, the output bias and the prediction through the delay)
feeds the QP of :mod:`k2gen.controllers.qp_stage` every sample. The QP is solved exactly by
a fixed number of steps of a dual active-set method (:mod:`k2gen.symbolic.dual_active_set`),
the same operations every sample. In C the step is three CasADi functions: ``prepare``
(front end, QP, the solver's start), ``iterate`` (one solver step, called a fixed number of
times in a loop) and ``finish`` (first move, state).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from k2gen.actuator.model import SINGLE_MODEL, HammersteinModel, Limits
from k2gen.controllers.front_end import (
    DEFAULT_BASES,
    INIT_ONLY,
    OUTPUTS,
    OUTPUTS_FROM_STATE,
    calibration_table,
    carried_state,
    front_end,
    initial_state,
    layout_for,
    past_currents,
    state_after,
    state_signals,
    status_word,
)
from k2gen.controllers.qp_stage import (
    DEFAULT_HORIZONS,
    ESTIMATOR,
    N_ITERATIONS,
    QP_STATUS_BITS,
    SOLVER_SETTINGS,
    applied_move,
    carry_head,
    law_fields,
    solver_start,
    split_carry,
)
from k2gen.controllers.spec import CalibField, ControllerSpec, CrossCheck, Signal, SolverStages
from k2gen.symbolic import dual_active_set as das
from k2gen.symbolic import valve_bank as vb
from k2gen.symbolic.qp import Horizons

SUMMARY = (
    "Constrained horizon MPC (SPEC 5.1) behind the valve bank of k2_ampc: the bank picks "
    "the base model, delay and current lag that predict the last samples best, the "
    "normalized-gradient estimate corrects its pole and gain, an output bias gives the "
    "integral action and the pressure is predicted through the delay; then every sample "
    "the condensed QP over Hp = {hp}, Hc = {hc} with current range, slew-rate and soft "
    "overshoot constraints puts the predicted pressure on a first-order reference "
    "trajectory, solved exactly by {n} steps of a dual active-set method, the same "
    "operations every sample. The overshoot ceiling is a constraint on the predicted pressure. "
    "docs/robustness.md has the campaign that chose this design."
)


def build_stages(prefix: str, limits: Limits, horizons: Horizons, real: str,
                 bases: Sequence[HammersteinModel]
                 ) -> tuple[tuple[CalibField, ...], tuple[CrossCheck, ...],
                            tuple[Signal, ...], SolverStages, ca.Function]:
    """Calibration, relations, state, the prepare/iterate/finish stages and init."""
    fields, checks = calibration_table(limits, ESTIMATOR, bases, law_fields())
    layout = layout_for(bases)
    n = horizons.n
    state = state_signals(layout, ESTIMATOR, bases)
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    step_names = [f.name for f in fields if f.name not in INIT_ONLY]
    x = ca.SX.sym("x", len(state))
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    step_inputs = [x, *[c[k] for k in step_names], calib_ok, p_meas, p_ref]
    step_input_names = ["x", *step_names, "calib_ok", "p_meas", "p_ref"]

    qp_vec, carry, it0, G = _prepare_outputs(xs, c, calib_ok, p_meas, p_ref, limits,
                                             horizons, bases)
    # dense: the iterations read every entry, structural zeros included
    prepare = ca.Function(f"{prefix}_prepare", step_inputs,
                          [ca.densify(qp_vec), ca.densify(carry), ca.densify(it0)],
                          step_input_names, ["qp", "carry", "iterate"])
    iterate = das.iteration_function(f"{prefix}_iterate", G, qp_vec.shape[0],
                                     SOLVER_SETTINGS[real])

    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(1))
    finish_names = ["r_open_bar", "dw_max_ma"]
    x_next, u, status, error = _finish_outputs(xs, carry_in, it_in, c, calib_ok, limits,
                                               layout, n)
    finish = ca.Function(f"{prefix}_finish",
                         [x, carry_in, it_in, *[c[k] for k in finish_names], calib_ok],
                         [x_next, u, status, error],
                         ["x", "carry", "it", *finish_names, "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    x0 = initial_state(layout, ESTIMATOR, c)
    init = ca.Function(f"{prefix}_casadi_init", [c[f.name] for f in fields], [x0],
                       [f.name for f in fields], ["x0"])
    stages = SolverStages(prepare, iterate, N_ITERATIONS, finish, finish_names)
    return fields, checks, state, stages, init


def _prepare_outputs(xs: list[ca.SX], c: dict[str, ca.SX], calib_ok: ca.SX, p_meas: ca.SX,
                     p_ref: ca.SX, limits: Limits, horizons: Horizons,
                     bases: Sequence[HammersteinModel]
                     ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Front end, the QP from the predicted state, the solver's start.

    Returns the packed QP, the carry to finish, the solver's starting point and ``G``.
    """
    fe = front_end(xs, c, p_meas, p_ref, calib_ok, limits, ESTIMATOR, bases)
    qp_vec, to_finish, it0, G = solver_start(fe, c, horizons, limits)
    carry = ca.vertcat(*carry_head(fe, to_finish), *carried_state(fe))
    return qp_vec, carry, it0, G


def _finish_outputs(xs: list[ca.SX], carry_in: ca.SX, it_in: ca.SX, c: dict[str, ca.SX],
                    calib_ok: ca.SX, limits: Limits, layout: vb.Hypotheses, n: int
                    ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """First move, clutch open, next state."""
    (meas_ok, ref_ok, r, error), to_finish, carried = split_carry(carry_in, n)
    u_past = past_currents(xs, layout, ESTIMATOR)
    solver_ok, u = applied_move(it_in[:n], to_finish, u_past[0], r, c["r_open_bar"],
                                calib_ok, limits.u_max_ma)
    x_next = ca.vertcat(*state_after(xs, carried, u, layout, ESTIMATOR))
    status = status_word(meas_ok, ref_ok, calib_ok, solver_ok)
    return x_next, u, status, error


def make_spec(prefix: str = "k2_cmpc", real: str = "double", horizons: Horizons | None = None,
              limits: Limits | None = None,
              bases: Sequence[HammersteinModel] | None = None) -> ControllerSpec:
    """The spec of k2_cmpc (``real="float"``: its twin) for the given horizons.

    ``bases`` are the base models of the valve bank (by default the thesis's two).
    """
    limits = limits or SINGLE_MODEL.limits
    horizons = horizons or DEFAULT_HORIZONS
    bases = tuple(bases or DEFAULT_BASES)
    fields, checks, state, stages, init = build_stages(prefix, limits, horizons, real, bases)
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=checks,
        state=state, outputs=OUTPUTS,
        status_bits=QP_STATUS_BITS,
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(hp=horizons.hp, hc=horizons.hc, n=N_ITERATIONS),
        outputs_from_state=OUTPUTS_FROM_STATE,
        init_only=tuple(n for n in INIT_ONLY if n in {f.name for f in fields}),
        solver=stages,
    )
