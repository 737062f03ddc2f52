"""The campaign's engines, by name: which code runs a chunk (issue 26).

``numpy`` (:mod:`k2gen.campaign.runner`): the C controllers in batch, the numpy plant with
numpy's Generator noise, the metrics of :mod:`k2gen.sil.metrics`. ``c``
(:mod:`k2gen.campaign.c_runner`): controller, C plant and metrics in one C call per chunk,
with the counter-based noise of :mod:`k2gen.actuator.noise`. The two draw different noise,
so their rows differ run by run (not in their statistics); a campaign's key names the
engine, so chunks of one are never taken for the other's.

:data:`DEFAULT_ENGINE` stays ``numpy`` while the corners of §7's envelope at the
three-region model's 21 bar boundary (50 %, delay 3, lag 5 ms, gain x0.7) pass or fail by
the luck of their noise draw: with the counter-based noise, one of them fails on its fixed
seed for every shipped controller (time constant x0.7 for the k2_ampc family and k2_alqr,
x1.3 for k2_cmpc and k2_mmpc). Switching waits for controllers that hold those corners
under any noise (issue 27; docs/hydraulics.md counts the passes over noise seeds).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from k2gen.errors import K2GenError

if TYPE_CHECKING:  # the CLI reads ENGINES without loading the engines
    from k2gen.actuator.envelope import EnvelopeSample
    from k2gen.sil.suite import Generated

#: the longest soak a campaign takes, s of simulated operation per controller (about 12
#: days: 1e9 steps, hours of a machine's time); here, so that the CLI reads it unloaded
SOAK_MAX_S = 1e6
#: engine name -> the module whose ``run_chunk`` runs a chunk
ENGINES = {"numpy": "k2gen.campaign.runner", "c": "k2gen.campaign.c_runner"}
DEFAULT_ENGINE = "numpy"
#: the levels of a campaign's step, fractions of P_max (:data:`k2gen.campaign.runner.LEVELS`)
LEVELS = (0.25, 0.5, 0.75)


def check_engine(engine: str) -> str:
    """``engine`` if it is one of :data:`ENGINES`, else one error naming the field."""
    if engine not in ENGINES:
        raise K2GenError("--engine", f"one of {sorted(ENGINES)}", engine)
    return engine


def run_chunk(prefix: str, samples: list[EnvelopeSample],
              levels: tuple[float, ...] = LEVELS, generated: Generated | None = None,
              calibration: Mapping[str, float] | None = None,
              engine: str = DEFAULT_ENGINE) -> list[dict]:
    """One row per sample and level, from ``engine`` (:func:`k2gen.campaign.runner.run_chunk`)."""
    import importlib

    module = importlib.import_module(ENGINES[check_engine(engine)])
    return module.run_chunk(prefix, samples, levels, generated, calibration)
