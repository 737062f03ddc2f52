"""Controllers for a given actuator: limits from its model file, calibration defaults from it.

``k2gen codegen --model FILE`` builds every controller with the file's U_max, P_max and Ts
and these derived defaults (the built-in ``make codegen`` output does not use this module):

- every controller: the valve bank's one base model is the file's (its regions, blended,
  the delays 0-3 samples on top of the file's delay, the lags on top of its lag);
- weights that act per sample, rescaled from the 1 ms they were tuned at: k2_cmpc's and
  k2_mmpc's increment weight by ``(1 ms / Ts)^2``, the slew bound (each of k2_mmpc's
  controllers' own) by ``Ts / 1 ms``;
- k2_mmpc's switch takes its pressure thresholds from the file's three regions (its low,
  medium and high pressure groups); a valve with another number of regions has no
  multi-model switch (:func:`applicable`).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

from k2gen.actuator.model import HammersteinModel, read_model_file
from k2gen.actuator.model_file import file_sha256
from k2gen.controllers.catalogue import controller
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError

TUNED_TS_S = 1e-3


def per_sample_factors(model: HammersteinModel) -> dict[str, float]:
    """Factors on the defaults of the fields that act per sample, for ``model``'s Ts."""
    scale = TUNED_TS_S / model.limits.ts_s
    return {"r_dw": scale ** 2, "dw_max_ma": 1.0 / scale}


def spec_for_model(prefix: str, model: HammersteinModel, actuator: str) -> ControllerSpec:
    """The spec of ``prefix`` generated for ``model``; ``actuator`` names it in the files.

    Raises
    ------
    K2GenError
        When a derived default is outside the field's range (for example k2_cmpc's slew
        bound per sample at a long sample time), naming the field.

    """
    actuator = " ".join(actuator.replace("*/", "* /").split())  # it goes into C comments
    entry = controller(prefix)
    spec = entry.architecture.build(prefix, entry.real, model)
    factors = per_sample_factors(model)
    fields = []
    for f in spec.calib:
        # k2_mmpc's controllers have their own slew bound, ``dw_max_ma_<number>``
        name = re.sub(r"_\d+$", "", f.name)
        if name not in factors:
            fields.append(f)
            continue
        value = f.default * factors[name]
        if not f.contains(value):
            raise K2GenError(f"{prefix}.{f.name} from the model file", f.allowed(), value)
        fields.append(replace(f, default=value))
    out = replace(spec, calib=tuple(fields), actuator=actuator,
                  summary=f"{spec.summary} Calibrated for the actuator {actuator}.")
    out.calibration()  # the derived defaults must keep every relation between fields
    return out


def applicable(prefix: str, model: HammersteinModel) -> bool:
    """Whether ``prefix`` can be generated for ``model`` (k2_mmpc's switch needs three regions)."""
    return controller(prefix).architecture.fits_model(model)


def specs_for_model_file(path: str | Path, prefixes: list[str]
                         ) -> tuple[HammersteinModel, dict[str, ControllerSpec]]:
    """Read a model file and build the spec of every prefix for it.

    The files generated from these specs name the model file by its name and SHA-256.
    """
    model = read_model_file(path)
    ref = f"{Path(path).name} (model {model.name}, SHA-256 {file_sha256(path)})"
    return model, {p: spec_for_model(p, model, ref) for p in prefixes}
