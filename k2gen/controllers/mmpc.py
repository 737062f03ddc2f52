"""k2_mmpc: the thesis's multi-MPC bank (chapter 3) as one fixed-step C controller.

All 11 controllers of :mod:`k2gen.controllers.mmpc_table` keep their state estimate every
sample (model pressure and output disturbance, from the current that was applied); the
switch picks one, and only that one's QP is solved: its weights, bounds and model constants
are picked by a one-hot, so every sample runs the same operations. The QP is the MPC
Toolbox form over the thesis's horizon (Hp = 150, 20 for controller 10) with the moves
blocked (:mod:`k2gen.symbolic.blocked_mpc`), solved by the fixed-iteration interior-point
method k2_cmpc uses. The three models are constants of generation (the three-region model);
each controller's weights and bounds are calibration.

In C the step is ``prepare`` (guards, estimates, switch, QP), ``iterate`` (a fixed number
of times) and ``finish`` (first move, dead-zone inverse of the active model, every model
moved by the applied current).
"""

from __future__ import annotations

import casadi as ca

from k2gen.actuator.model import THREE_REGION_MODEL, HammersteinModel, Limits
from k2gen.controllers import mmpc_table as table
from k2gen.controllers.spec import CalibField, ControllerSpec, Signal, SolverStages, StatusBit
from k2gen.symbolic.blocked_mpc import (
    BlockedInputs,
    Blocks,
    blocked_qp,
    inequality_rows,
    prediction,
    selected,
)
from k2gen.symbolic.deadzone import dead_zone_inverse
from k2gen.symbolic.guards import guarded_reference, measurement_ok
from k2gen.symbolic.ipm import (
    IpmSettings,
    inequality_form,
    ipm_start,
    iteration_function,
    pack_qp,
)
from k2gen.symbolic.logic import both, clamp, in_range, negate, select

N_BLOCKS = 4
N_ITERATIONS = 10
CLOSED_VALVE_MA = 0.5
IPM_SETTINGS = {"double": IpmSettings(mu_floor=1e-10, positive_floor=1e-14),
                "float": IpmSettings(mu_floor=1e-10, positive_floor=1e-10)}
BANK = table.THESIS_BANK
NUMBERS = tuple(s.number for s in BANK)
#: the longest time since a switch the output counts, s (then it stays there)
SINCE_SWITCH_MAX_S = 3600.0

STATUS_BITS = (
    StatusBit(0, "MEAS_REJECTED", "p_meas was NaN, +-Inf or outside [p_meas_min_bar, "
              "p_meas_max_bar]: the active model's prediction was used, no estimate moved"),
    StatusBit(1, "REF_CLAMPED", "p_ref was outside [0, P_max] (clamped) or NaN (last "
              "reference kept)"),
    StatusBit(2, "CALIB_INVALID", "a calibration field is outside its range: u = 0 mA, the "
              "estimates and the switch frozen"),
    StatusBit(3, "SOLVER_FAILED", "the QP solver produced a non-finite iterate: the last "
              "move is held and the next sample starts cold"),
)

OUTPUTS = (
    Signal("pred_error", "bar", "measurement minus the active controller's prediction"),
    Signal("active", "-", "number of the active controller, 1..11 (thesis numbering)"),
    Signal("since_switch_s", "s", "time since the active controller last changed"),
    Signal("w", "mA", "virtual input of the active controller (current above its dead zone)"),
)
OUTPUTS_FROM_STATE = (("active", "active"), ("since_switch_s", "since_switch_s"),
                      ("w", "w_active"))

SUMMARY = (
    "The thesis's multi-MPC (ch. 3, SPEC 5.2): 11 MPC controllers on the three models of the "
    "three-region valve, in the MPC Toolbox form (3.6) with increments of the virtual input "
    "and an output-disturbance estimate each; every controller's estimate runs every sample "
    "(bumpless switching), a switch with hysteresis picks one by the measured pressure and "
    "the reference, and its QP over Hp = 150 ({blocks} blocked moves, one slack) is solved by "
    "{n} interior-point iterations. Default: the retuned bank of docs/mmpc.md, which meets "
    "SPEC 3 on the three-region plant; preset thesis gives the thesis's weights."
)


def _combos() -> list[tuple[int, int]]:
    """The distinct (model, horizon) pairs of the bank: one set of constants each."""
    return sorted({(s.model, s.hp) for s in BANK})


def calibration_table(limits: Limits, bank=table.RETUNED_BANK) -> tuple[CalibField, ...]:
    """Each controller's weights and bounds, then the shared settings and guards."""
    f = CalibField
    fields = []
    for s in bank:
        # the command is clamped to U_max anyway; the thesis prints w_max rounded up
        w_top = limits.u_max_ma
        k = s.number
        fields += [
            f(f"q_p_{k}", s.q_p, 0.0, 1e6, "1/bar^2", f"controller {k}: pressure weight Q_p",
              lo_open=True),
            f(f"r_{k}", s.r, 0.0, 1e6, "1/mA^2", f"controller {k}: increment weight R",
              lo_open=True),
            f(f"w_max_{k}", s.w_max_ma, 0.0, w_top, "mA",
              f"controller {k}: largest virtual input", lo_open=True),
            f(f"dw_min_{k}", s.dw_min_ma, -w_top, 0.0, "mA",
              f"controller {k}: lowest increment per sample", hi_open=True),
        ]
    p_max = limits.p_max_bar
    fields += [
        f("d_gain", table.DISTURBANCE_GAIN, 0.0, 1.0, "-",
          "output-disturbance estimate: share of the prediction error taken per sample",
          lo_open=True),
        f("p_hyst_bar", table.P_HYSTERESIS_BAR, 0.0, 2.0, "bar",
          "hysteresis of the pressure thresholds of the switch"),
        f("r_hyst_bar", table.R_HYSTERESIS_BAR, 0.0, 2.0, "bar",
          "hysteresis of the reference thresholds of the switch"),
        f("r_open_bar", table.R_OPEN_BAR, 0.0, 0.1 * p_max, "bar",
          "at or below this reference controller 11 (release) is active"),
        f("rho_slack", table.SLACK_WEIGHT, 0.0, 1e12, "1/bar^2",
          "penalty of the pressure-bound slack", lo_open=True),
        f("p_meas_min_bar", -0.05 * p_max, -p_max, 0.0, "bar", "plausible measurement: lowest"),
        f("p_meas_max_bar", 1.1 * p_max, 0.5 * p_max, 2.0 * p_max, "bar",
          "plausible measurement: highest"),
    ]
    return tuple(fields)


def state_signals(n_blocks: int, valve: table.Valve) -> tuple[Signal, ...]:
    """Every controller's estimate, the switch, the last command, the solver's warm start."""
    est = []
    for k in NUMBERS:
        est += [Signal(f"x_hat_{k}", "bar", f"controller {k}: model pressure"),
                Signal(f"d_hat_{k}", "bar", f"controller {k}: output disturbance")]
    latches = [Signal(f"p_latch_{i}", "-", f"switch: above pressure threshold {t:g} bar")
               for i, t in enumerate(valve.region_bounds_bar)]
    latches += [Signal(f"r_latch_{i}", "-", f"switch: above reference threshold {t:g} bar")
                for i, t in enumerate(valve.r_thresholds_bar)]
    return (*est, Signal("u_prev", "mA", "current applied last"),
            Signal("r_prev", "bar", "last reference used"), *latches,
            Signal("active", "-", "active controller, 1..11"),
            Signal("since_switch_s", "s", "time since the last switch"),
            Signal("w_active", "mA", "virtual input of the active controller"),
            *[Signal(f"qp_warm_{i}", "-", f"previous QP solution, entry {i}")
              for i in range(n_blocks + 1)])


class _Layout:
    """Indices of the state vector."""

    def __init__(self, n_blocks: int, valve: table.Valve) -> None:
        names = [s.name for s in state_signals(n_blocks, valve)]
        self.valve = valve
        self.index = {n: i for i, n in enumerate(names)}
        self.n = len(names)
        self.n_blocks = n_blocks


def _switch(xs, c, p_used, r, layout: _Layout):
    """New latches, the active controller as a one-hot over the bank, and its number."""
    ix, valve = layout.index, layout.valve
    p_l = [_latch(p_used, t, c["p_hyst_bar"], xs[ix[f"p_latch_{i}"]])
           for i, t in enumerate(valve.region_bounds_bar)]
    r_l = [_latch(r, t, c["r_hyst_bar"], xs[ix[f"r_latch_{i}"]])
           for i, t in enumerate(valve.r_thresholds_bar)]
    model = sum(p_l, ca.SX(0))
    releasing = r <= c["r_open_bar"]
    onehot = {}
    for model_k, (thresholds, members) in table.GROUPS.items():
        sub = sum((r_l[valve.r_thresholds_bar.index(t * valve.model.limits.p_max_bar)]
                   for t in thresholds), ca.SX(0))
        for pos, k in enumerate(members):
            onehot[k] = both(negate(releasing), both(model == model_k, sub == pos))
    onehot[11] = releasing
    weights = [onehot[k] for k in NUMBERS]
    number = sum((w * k for w, k in zip(weights, NUMBERS, strict=True)), ca.SX(0))
    return p_l, r_l, weights, number


def _latch(value, threshold, band, previous):
    return select(value >= threshold + band, 1.0,
                  select(value < threshold - band, 0.0, previous))


def _pick(weights, values):
    return sum((w * v for w, v in zip(weights, values, strict=True)), ca.SX(0))


def build_stages(prefix: str, valve: table.Valve, blocks_n: int, real: str):
    """prepare, iterate, finish and init as CasADi functions."""
    limits = valve.model.limits
    fields = calibration_table(limits)
    c = {f.name: ca.SX.sym(f.name) for f in fields}
    names = [f.name for f in fields]
    layout = _Layout(blocks_n, valve)
    x = ca.SX.sym("x", layout.n)
    xs = ca.vertsplit(x)
    calib_ok, p_meas, p_ref = ca.SX.sym("calib_ok"), ca.SX.sym("p_meas"), ca.SX.sym("p_ref")
    qp_vec, carry, it0, G = _prepare(xs, c, p_meas, p_ref, limits, layout)
    step_in = [x, *[c[k] for k in names], calib_ok, p_meas, p_ref]
    step_names = ["x", *names, "calib_ok", "p_meas", "p_ref"]
    prepare = ca.Function(f"{prefix}_prepare", step_in,
                          [ca.densify(qp_vec), ca.densify(carry), ca.densify(it0)],
                          step_names, ["qp", "carry", "iterate"])
    n = blocks_n + 1
    iterate = iteration_function(f"{prefix}_iterate", G, qp_vec.shape[0], n,
                                 IPM_SETTINGS[real])
    carry_in = ca.SX.sym("carry", carry.shape[0])
    it_in = ca.SX.sym("it", iterate.size1_in(1))
    outs = _finish(xs, carry_in, it_in, calib_ok, limits, layout)
    finish = ca.Function(f"{prefix}_finish", [x, carry_in, it_in, calib_ok], list(outs),
                         ["x", "carry", "it", "calib_ok"],
                         ["x_next", "u", "status", "pred_error"])
    x0 = [0.0] * layout.n
    x0[layout.index["active"]] = 11.0
    init = ca.Function(f"{prefix}_casadi_init", [c[k] for k in names], [ca.DM(x0)], names,
                       ["x0"])
    return fields, SolverStages(prepare, iterate, N_ITERATIONS, finish, ()), init


def _prepare(xs, c, p_meas, p_ref, limits: Limits, layout: _Layout):
    """Guards, estimates, switch, the active controller's QP, the solver's start."""
    ix, U, P = layout.index, limits.u_max_ma, limits.p_max_bar
    x_hat = [xs[ix[f"x_hat_{k}"]] for k in NUMBERS]
    d_hat = [xs[ix[f"d_hat_{k}"]] for k in NUMBERS]
    prev_onehot = [xs[ix["active"]] == k for k in NUMBERS]
    meas_ok = measurement_ok(p_meas, c["p_meas_min_bar"], c["p_meas_max_bar"])
    r, ref_ok = guarded_reference(p_ref, xs[ix["r_prev"]], P)
    predicted = _pick(prev_onehot, [xh + dh for xh, dh in zip(x_hat, d_hat, strict=True)])
    p_used = select(meas_ok, p_meas, predicted)
    error = p_used - predicted
    # every controller's disturbance follows what its model misses (nothing is learned from
    # a rejected measurement)
    d_next = [select(meas_ok, dh + c["d_gain"] * (p_used - xh - dh), dh)
              for xh, dh in zip(x_hat, d_hat, strict=True)]
    u_prev = xs[ix["u_prev"]]
    regions = [layout.valve.region(s) for s in BANK]
    w_prev = [ca.fmax(u_prev - reg.u_dz_ma, 0.0) for reg in regions]
    p_l, r_l, onehot, number = _switch(xs, c, p_used, r, layout)
    pick = {key: _pick(onehot, [c[f"{key}_{k}"] for k in NUMBERS])
            for key in ("q_p", "r", "w_max", "dw_min")}
    combos = _combos()
    blocks = [Blocks.spread(hp, layout.n_blocks) for _, hp in combos]
    combo_w = [_pick(onehot, [float((s.model, s.hp) == cm) for s in BANK]) for cm in combos]
    model_regions = layout.valve.model.regions
    preds = [prediction(model_regions[m].pole, model_regions[m].gain_bar_per_ma, b, U, P)
             for (m, _), b in zip(combos, blocks, strict=True)]
    data = BlockedInputs(_pick(onehot, x_hat), _pick(onehot, d_next), _pick(onehot, w_prev), r,
                         pick["q_p"], pick["r"], pick["w_max"], pick["dw_min"], c["rho_slack"])
    # every combination shares one pattern of G: the bounded samples differ per horizon,
    # not their number, so the active one's constants fill the same rows
    qp = blocked_qp(selected(combo_w, preds), data, blocks[0], U, P)
    G, h = inequality_form(qp.A, qp.lower, qp.upper, *inequality_rows(blocks[0]))
    warm = ca.vertcat(*[xs[ix[f"qp_warm_{i}"]] for i in range(layout.n_blocks + 1)])
    it0 = ipm_start(G, h, qp.scale(warm))
    u_dz_active = _pick(onehot, [reg.u_dz_ma for reg in regions])
    carry = ca.vertcat(meas_ok, ref_ok, r, error, number, data.w_prev_ma, u_dz_active,
                       *p_l, *r_l, *d_next, qp.col_scale)
    return pack_qp(qp.H, qp.g, G, h), carry, it0, G


def _finish(xs, carry_in, it_in, calib_ok, limits: Limits, layout: _Layout):
    """First move, dead-zone inverse of the active model, every model moved, next state."""
    ix, U = layout.index, limits.u_max_ma
    n_p, n_r = len(layout.valve.region_bounds_bar), len(layout.valve.r_thresholds_bar)
    head = ca.vertsplit(carry_in)
    meas_ok, ref_ok, r, error, number, w_prev, u_dz = head[:7]
    latches = head[7:7 + n_p + n_r]
    d_next = head[7 + n_p + n_r:7 + n_p + n_r + len(NUMBERS)]
    col_scale = carry_in[7 + n_p + n_r + len(NUMBERS):]
    n = layout.n_blocks + 1
    raw = it_in[:n] * col_scale
    solver_ok = ca.SX(1.0)
    for i in range(n):
        solver_ok = both(solver_ok, in_range(raw[i], -1e6, 1e6))
    solution = [select(solver_ok, raw[i], 0.0) for i in range(n)]
    w = clamp(w_prev + select(solver_ok, solution[0] * U, 0.0), 0.0, U - u_dz)
    # the solver reaches a closed valve only to within its accuracy (as in k2_cmpc)
    w = select(w > CLOSED_VALVE_MA, w, 0.0)
    w = select(calib_ok, w, 0.0)
    u = dead_zone_inverse(w, u_dz, U)
    x_next = list(xs)
    for k, s, dn in zip(NUMBERS, BANK, d_next, strict=True):
        reg = layout.valve.region(s)
        x_old = xs[ix[f"x_hat_{k}"]]
        moved = reg.pole * x_old + reg.gain_bar_per_ma * ca.fmax(u - reg.u_dz_ma, 0.0)
        x_next[ix[f"x_hat_{k}"]] = select(calib_ok, moved, x_old)
        x_next[ix[f"d_hat_{k}"]] = select(calib_ok, dn, xs[ix[f"d_hat_{k}"]])
    names = [*(f"p_latch_{i}" for i in range(n_p)), *(f"r_latch_{i}" for i in range(n_r))]
    for name, value in zip(names, latches, strict=True):
        x_next[ix[name]] = select(calib_ok, value, xs[ix[name]])
    active_old = xs[ix["active"]]
    active = select(calib_ok, number, active_old)
    since = xs[ix["since_switch_s"]]
    x_next[ix["active"]] = active
    x_next[ix["since_switch_s"]] = select(active == active_old,
                                          ca.fmin(since + limits.ts_s, SINCE_SWITCH_MAX_S), 0.0)
    x_next[ix["u_prev"]] = u
    x_next[ix["r_prev"]] = r
    x_next[ix["w_active"]] = w
    for i in range(n):
        x_next[ix[f"qp_warm_{i}"]] = select(calib_ok, solution[i], xs[ix[f"qp_warm_{i}"]])
    status = (select(meas_ok, 0.0, 1.0) + select(ref_ok, 0.0, 2.0)
              + select(calib_ok, 0.0, 4.0) + select(solver_ok, 0.0, 8.0))
    return ca.vertcat(*x_next), u, status, error


def make_spec(prefix: str = "k2_mmpc", real: str = "double", n_blocks: int = N_BLOCKS,
              model: HammersteinModel | None = None) -> ControllerSpec:
    """The spec of k2_mmpc (``real="float"``: its twin) with ``n_blocks`` blocked moves.

    ``model`` (three regions; the thesis's by default) gives the bank's three models, the
    switch's pressure thresholds and the limits.
    """
    valve = table.Valve(model or THREE_REGION_MODEL)
    limits = valve.model.limits
    fields, stages, init = build_stages(prefix, valve, n_blocks, real)
    thesis = {}
    for s in table.THESIS_BANK:
        thesis.update({f"q_p_{s.number}": s.q_p, f"r_{s.number}": s.r,
                       f"w_max_{s.number}": s.w_max_ma, f"dw_min_{s.number}": s.dw_min_ma})
    return ControllerSpec(
        prefix=prefix, real=real, limits=limits, calib=fields, cross_checks=(),
        state=state_signals(n_blocks, valve), outputs=OUTPUTS, status_bits=STATUS_BITS,
        step=stages.composed_step(prefix), init=init,
        summary=SUMMARY.format(blocks=n_blocks, n=N_ITERATIONS),
        outputs_from_state=OUTPUTS_FROM_STATE, presets={"thesis": thesis}, solver=stages,
    )
