"""One controller from the front end and a law: symbols, step or stages, init, the spec.

Every architecture is :func:`assemble` of the front end
(:class:`k2gen.controllers.front_end.FrontEnd`) and its law (:mod:`k2gen.controllers.law`).
The step's inputs are the same for all: ``(x, calib, calib_ok, p_meas, p_ref)``, ``calib``
one vector of every calibration field in the struct's order (the C passes the state's slot
of reals that holds it); its outputs ``(x_next, u, status, pred_error, <the law's
outputs>...)``. The state
is the front end's entries, then the law's. A staged law's step is three functions:
``prepare`` (front end and the law's problem; the carry to finish is the front end's carry
head, the law's carry, the front end's state after the sample), the law's ``iterate`` and
``finish`` (the law's move, the front end's gate, the next state).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from k2gen.controllers.front_end import CARRY_HEAD, FrontEnd
from k2gen.controllers.law import Law, MoveLaw, StagedLaw
from k2gen.controllers.spec import REAL_TYPES, CalibField, ControllerSpec, SolverStages
from k2gen.errors import K2GenError


@dataclass(frozen=True)
class _Symbols:
    """The step's symbolic inputs, and the state split between front end and law."""

    c: dict[str, ca.SX]
    index: dict[str, int]
    calib: ca.SX
    x: ca.SX
    calib_ok: ca.SX
    p_meas: ca.SX
    p_ref: ca.SX
    n_front: int

    @property
    def inputs(self) -> list[ca.SX]:
        return [self.x, self.calib, self.calib_ok, self.p_meas, self.p_ref]

    @property
    def input_names(self) -> list[str]:
        return ["x", "calib", "calib_ok", "p_meas", "p_ref"]

    def parts(self) -> tuple[list[ca.SX], list[ca.SX]]:
        """The front end's state entries and the law's."""
        xs = ca.vertsplit(self.x)
        return xs[:self.n_front], xs[self.n_front:]


def assemble(front: FrontEnd, law: Law, prefix: str, real: str = "double") -> ControllerSpec:
    """The spec of the controller ``prefix``: ``front`` and ``law``, C reals of type ``real``.

    Raises
    ------
    K2GenError
        When ``real`` is not one of :data:`k2gen.controllers.spec.REAL_TYPES`.

    """
    if real not in REAL_TYPES:
        raise K2GenError("real", f"one of {list(REAL_TYPES)}", real)
    staged = isinstance(law, StagedLaw)
    if not staged and not isinstance(law, MoveLaw):
        raise TypeError(f"{type(law).__name__} has neither move nor prepare/iteration/finish")
    fields, checks = front.calibration(law.fields)
    state = (*front.state, *law.state)
    names = {f.name for f in fields}
    init_only = tuple(n for n in front.init_only if n in names)
    sym = _symbols(fields, len(state), len(front.state))
    stages = _stages(front, law, prefix, real, sym) if staged else None
    step = stages.composed_step(prefix) if stages else _step(front, law, prefix, sym)
    x0 = ca.vertcat(front.initial_state(sym.c), *law.initial_state(sym.c))
    init = _function(f"{prefix}_casadi_init", [sym.calib], [x0], ["calib"], ["x0"])
    _check_unread((stages.prepare, stages.finish) if stages else (step,), sym,
                  (*init_only, *front.contract_only))
    return ControllerSpec(
        prefix=prefix, real=real, limits=front.limits, calib=fields, cross_checks=checks,
        state=state, outputs=(*front.outputs, *law.outputs),
        status_bits=(*front.status_bits, *law.status_bits), step=step, init=init,
        summary=law.summary,
        outputs_from_state=(*front.outputs_from_state, *law.outputs_from_state),
        init_only=init_only, contract_only=front.contract_only, solver=stages,
        hypotheses=front.hypotheses,
    )


def _function(name: str, inputs: list[ca.SX], outputs: list[ca.SX], input_names: list[str],
              output_names: list[str]) -> ca.Function:
    """A CasADi function with each repeated subexpression once, as the C evaluates it.

    The emitter prints CasADi's common-subexpression-eliminated graph; CasADi's CSE can
    merge subexpressions that round differently (the valve bank's judged bases differed
    from the unmerged graph by one ulp), so the Python reference evaluates that graph too.
    """
    return ca.Function(name, inputs, outputs, input_names, output_names, {"cse": True})


def _check_unread(functions: tuple[ca.Function, ...], sym: _Symbols,
                  names: tuple[str, ...]) -> None:
    """Raise when a step function reads a field that only init or the contract may read.

    The step gets the whole calibration vector, but the C checks only the step's fields
    every sample (``step_tests``): a field init or the contract alone reads is not checked
    then, and a torn write of it would reach the law.
    """
    for fn in functions:
        outs = ca.vertcat(*fn.call(fn.sx_in()))
        calib_in = fn.sx_in(fn.index_in("calib"))
        for name in names:
            if ca.depends_on(outs, calib_in[sym.index[name]]):
                raise K2GenError(f"the calibration fields {fn.name()} reads",
                                 "none that only init or the contract reads", name)


def _symbols(fields: tuple[CalibField, ...], n_state: int, n_front: int) -> _Symbols:
    """The inputs; the calibration is one vector, each field an entry of its own."""
    calib = ca.SX.sym("calib", len(fields))
    c = {f.name: calib[i] for i, f in enumerate(fields)}
    index = {f.name: i for i, f in enumerate(fields)}
    return _Symbols(c, index, calib, ca.SX.sym("x", n_state), ca.SX.sym("calib_ok"),
                    ca.SX.sym("p_meas"), ca.SX.sym("p_ref"), n_front)


def _step(front: FrontEnd, law: MoveLaw, prefix: str, sym: _Symbols) -> ca.Function:
    """The single-stage step: front end, the law's move, the gate, the next state."""
    xs_front, x_law = sym.parts()
    fe = front.evaluate(xs_front, sym.c, sym.p_meas, sym.p_ref, sym.calib_ok)
    move = law.move(fe, sym.c, x_law)
    u = front.gate(move.u_ma, fe.r_bar, sym.c, sym.calib_ok)
    x_next = ca.vertcat(*front.next_state(fe, u), *move.state)
    status = front.status(fe.meas_ok, fe.ref_ok, sym.calib_ok, move.solver_ok) + move.flags
    copied = {o for o, _ in law.outputs_from_state}
    law_outputs = [s.name for s in law.outputs if s.name not in copied]
    if len(law_outputs) != len(move.outputs):
        raise ValueError(f"{type(law).__name__}.move returned {len(move.outputs)} outputs "
                         f"for {law_outputs}")
    return _function(f"{prefix}_casadi_step", sym.inputs,
                     [x_next, u, status, fe.error_bar, *move.outputs],
                     sym.input_names, ["x_next", "u", "status", "pred_error", *law_outputs])


def _stages(front: FrontEnd, law: StagedLaw, prefix: str, real: str, sym: _Symbols
            ) -> SolverStages:
    """Prepare (front end, the law's problem), the law's iterate, finish (move, gate, state)."""
    if any(s.name not in {o for o, _ in law.outputs_from_state} for s in law.outputs):
        raise ValueError(f"{type(law).__name__}: a staged law's outputs must be state entries")
    xs_front, x_law = sym.parts()
    fe = front.evaluate(xs_front, sym.c, sym.p_meas, sym.p_ref, sym.calib_ok)
    prep = law.prepare(fe, sym.c, x_law)
    carry = ca.vertcat(*front.carry_head(fe), *prep.carry, *front.carried_state(fe))
    data = [] if prep.data is None else [prep.data]
    # dense: the iterations read every entry, structural zeros included
    prepare = _function(f"{prefix}_prepare", sym.inputs,
                        [ca.densify(v) for v in (*data, carry, prep.start)], sym.input_names,
                        [*([prep.data_name] if data else []), "carry", "iterate"])
    law_iterate = law.iteration(f"{prefix}_iterate", prep, real)
    iterate = _function(law_iterate.name(), law_iterate.sx_in(),
                        law_iterate.call(law_iterate.sx_in()), law_iterate.name_in(),
                        law_iterate.name_out())

    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(iterate.n_in() - 1))
    meas_ok, ref_ok, r_bar, error_bar = ca.vertsplit(carry_in[:CARRY_HEAD])
    k = CARRY_HEAD + len(prep.carry)
    carried = ca.vertsplit(carry_in[k:])
    fin = law.finish(carry_in[CARRY_HEAD:k], it_in, sym.c, sym.calib_ok, x_law,
                     front.past_currents(xs_front)[0])
    u = front.gate(fin.u_ma, r_bar, sym.c, sym.calib_ok)
    x_next = ca.vertcat(*front.state_after(xs_front, carried, u), *fin.state)
    status = front.status(meas_ok, ref_ok, sym.calib_ok, fin.solver_ok) + fin.flags
    finish = _function(f"{prefix}_finish",
                       [sym.x, carry_in, it_in, sym.calib, sym.calib_ok],
                       [x_next, u, status, error_bar],
                       ["x", "carry", "it", "calib", "calib_ok"],
                       ["x_next", "u", "status", "pred_error"])
    return SolverStages(prepare, iterate, law.n_iter, finish, prep.work_index)
