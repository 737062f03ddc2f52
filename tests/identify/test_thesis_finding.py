"""Thesis section 3.1.2: one region validates poorly on the three-region valve, three well."""

from __future__ import annotations

from k2gen.identify.fit import IdentifySettings, identify
from k2gen.identify.logs import read_log
from k2gen.identify.report import fit_figures


def test_one_region_validates_poorly_and_three_regions_well(bench_logs) -> None:
    steps, ramp = (read_log(p) for p in bench_logs["three"])
    one = identify(steps, IdentifySettings(regions=1))
    three = identify(steps, IdentifySettings(bands=(5.25, 21.0)))
    f1, f3 = fit_figures(one, ramp), fit_figures(three, ramp)
    assert f3.nrmse_pct > 97.0
    assert f3.max_abs_error_pct_pmax < 3.0
    assert f1.max_abs_error_pct_pmax > 3 * f3.max_abs_error_pct_pmax
    assert f1.nrmse_pct < f3.nrmse_pct - 5.0
