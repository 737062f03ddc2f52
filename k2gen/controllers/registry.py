"""The controllers k2gen generates, by prefix."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, partial

from k2gen.controllers import alqr, ampc, cmpc, mmpc
from k2gen.controllers.spec import ControllerSpec
from k2gen.errors import K2GenError

#: prefix -> (builder, C real type); every controller has a float32 twin ``<prefix>_f32``
CONTROLLERS: dict[str, tuple[Callable[..., ControllerSpec], str]] = {}
for _prefix, _estimator in (("k2_ampc", "ng"), ("k2_ampc_ug", "ug"), ("k2_ampc_kf", "kf"),
                            ("k2_ampc_ff", "ff")):
    CONTROLLERS[_prefix] = (partial(ampc.make_spec, estimator=_estimator), "double")
    CONTROLLERS[f"{_prefix}_f32"] = (partial(ampc.make_spec, estimator=_estimator), "float")
CONTROLLERS["k2_cmpc"] = (cmpc.make_spec, "double")
CONTROLLERS["k2_cmpc_f32"] = (cmpc.make_spec, "float")
CONTROLLERS["k2_alqr"] = (alqr.make_spec, "double")
CONTROLLERS["k2_alqr_f32"] = (alqr.make_spec, "float")
CONTROLLERS["k2_mmpc"] = (mmpc.make_spec, "double")
CONTROLLERS["k2_mmpc_f32"] = (mmpc.make_spec, "float")



@cache
def get_spec(prefix: str) -> ControllerSpec:
    """The spec of the controller ``prefix`` (built once per process).

    Raises
    ------
    K2GenError
        When ``prefix`` is not a known controller.

    """
    if prefix not in CONTROLLERS:
        raise K2GenError("controller", f"one of {sorted(CONTROLLERS)}", prefix)
    builder, real = CONTROLLERS[prefix]
    return builder(prefix=prefix, real=real)
