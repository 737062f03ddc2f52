"""Controllers for a given actuator: limits from its model file, calibration defaults from it.

``k2gen codegen --model FILE`` builds every controller with the file's U_max, P_max and Ts
and these derived defaults (the built-in ``make codegen`` output does not use this module):

- dead zone and initial estimate: the region that holds at 0 bar, where every pressure
  build-up starts (for a one-region model, that region);
- projection box: time constants from a third of the fastest region's to three times the
  slowest one's, gains from a third of the smallest to three times the largest: room for
  the drift of SPEC.md section 7 (x0.7..1.3) with a margin;
- weights that act per sample, rescaled from the 1 ms they were tuned at: the integral
  weights by ``(1 ms / Ts)^2`` (the integral grows by ``Ts * error`` per sample), k2_cmpc's
  slew bound by ``Ts / 1 ms`` and its increment weight by ``(1 ms / Ts)^2``;
- k2_ampc, its siblings and k2_cmpc: the valve bank's one base model is the file's (its regions,
  blended, the delays 0-3 samples on top of the file's delay, the lags on top of its lag);
- k2_mmpc's bank is built on the file's three regions (its low, medium and high pressure
  models, and the switch's pressure thresholds); a valve with another number of regions has
  no multi-model bank (:func:`applicable`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from k2gen.actuator.model import HammersteinModel, read_model_file
from k2gen.actuator.model_file import file_sha256
from k2gen.controllers import mmpc, mmpc_table
from k2gen.controllers.registry import CONTROLLERS
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError

TUNED_TS_S = 1e-3
BOX_FACTOR = 3.0


def _pole(tau_s: float, ts_s: float) -> float:
    return math.exp(-ts_s / tau_s)


def derived_defaults(model: HammersteinModel) -> dict[str, float]:
    """Calibration defaults that follow from ``model`` (every field any controller has)."""
    ts = model.limits.ts_s
    start = model.region(0.0)
    taus = [-ts / math.log(r.pole) for r in model.regions]
    gains = [r.gain_bar_per_ma for r in model.regions]
    scale = TUNED_TS_S / ts
    return {
        "u_dz_ma": start.u_dz_ma,
        "pole_init": start.pole,
        "gain_init_bar_per_ma": start.gain_bar_per_ma,
        "pole_min": _pole(min(taus) / BOX_FACTOR, ts),
        "pole_max": min(_pole(max(taus) * BOX_FACTOR, ts), 0.99999),
        "gain_min_bar_per_ma": min(gains) / BOX_FACTOR,
        "gain_max_bar_per_ma": min(max(gains) * BOX_FACTOR, 1.0),
        "q_int": scale ** 2,       # a factor: multiplies the tuned default
        "r_dw": scale ** 2,        # a factor
        "dw_max_ma": 1.0 / scale,  # a factor
    }


#: defaults above that multiply the tuned value instead of replacing it
SCALED = ("q_int", "r_dw", "dw_max_ma")


def spec_for_model(prefix: str, model: HammersteinModel, actuator: str) -> ControllerSpec:
    """The spec of ``prefix`` generated for ``model``; ``actuator`` names it in the files.

    Raises
    ------
    K2GenError
        When a derived default is outside the field's range (for example a delay longer
        than k2_cmpc's actuator model holds), naming the model field.

    """
    actuator = " ".join(actuator.replace("*/", "* /").split())  # it goes into C comments
    if prefix not in CONTROLLERS:
        raise K2GenError("controller", f"one of {sorted(CONTROLLERS)}", prefix)
    builder, real = CONTROLLERS[prefix]
    if prefix.startswith("k2_mmpc"):
        spec = mmpc.make_spec(prefix, real, model=model)
    elif prefix.startswith(("k2_ampc", "k2_cmpc")):
        spec = builder(prefix=prefix, real=real, limits=model.limits, bases=(model,))
    else:
        spec = builder(prefix=prefix, real=real, limits=model.limits)
    derived = derived_defaults(model)
    fields = []
    for f in spec.calib:
        if f.name not in derived:
            fields.append(f)
            continue
        value = f.default * derived[f.name] if f.name in SCALED else derived[f.name]
        if not f.contains(value):
            raise K2GenError(f"{prefix}.{f.name} from the model file", f.allowed(), value)
        fields.append(replace(f, default=value))
    out = replace(spec, calib=tuple(fields), actuator=actuator,
                  summary=f"{spec.summary} Calibrated for the actuator {actuator}.")
    out.calibration()  # the derived defaults must keep every relation between fields
    return out


def applicable(prefix: str, model: HammersteinModel) -> bool:
    """Whether ``prefix`` can be generated for ``model`` (the bank needs three regions)."""
    return not prefix.startswith("k2_mmpc") or len(model.regions) == mmpc_table.N_MODELS


def specs_for_model_file(path: str | Path, prefixes: list[str]
                         ) -> tuple[HammersteinModel, dict[str, ControllerSpec]]:
    """Read a model file and build the spec of every prefix for it.

    The files generated from these specs name the model file by its name and SHA-256.
    """
    model = read_model_file(path)
    ref = f"{Path(path).name} (model {model.name}, SHA-256 {file_sha256(path)})"
    return model, {p: spec_for_model(p, model, ref) for p in prefixes}
