"""The catalogue is the one list of controllers: complete, consistent, and open to a new entry."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from k2gen.controllers import catalogue
from k2gen.errors import K2GenError
from k2gen.native.build import baseline_defines, baseline_of, baseline_source, has_baseline

ROOT = Path(__file__).resolve().parents[2]


def test_names_and_precisions() -> None:
    names = [a.name for a in catalogue.architectures()]
    assert len(names) == len(set(names))
    for arch in catalogue.architectures():
        assert arch.precisions[0] == "double"
        assert arch.prefixes == tuple(arch.prefix(r) for r in arch.precisions)
        for prefix in arch.prefixes:
            entry = catalogue.controller(prefix)
            assert entry.architecture is arch and entry.float64 == arch.name
            assert catalogue.get_spec(prefix).real == entry.real
            assert catalogue.get_spec(prefix).prefix == prefix


def test_every_shipped_controller_has_budgets_a_page_and_a_thesis_row() -> None:
    for prefix in catalogue.prefixes(shipped_only=True):
        entry = catalogue.controller(prefix)
        assert entry.cost is not None and entry.budget is not None, prefix
        assert entry.cost.x86_instructions_per_step > 0
        assert (ROOT / entry.architecture.page).is_file()
        assert entry.architecture.thesis is not None


def test_hand_written_twins_are_the_baseline_source_s_variants() -> None:
    source = baseline_source().read_text()
    for prefix, entry in catalogue.controllers().items():
        defines = entry.architecture.hand_written
        assert has_baseline(prefix) == (defines is not None)
        if defines is None:
            assert baseline_of(prefix, entry.real) == catalogue.architecture("k2_ampc").prefix(
                entry.real)
            continue
        assert all(f"defined({d})" in source for d in defines)
        assert ("-DK2B_F32" in baseline_defines(prefix)) == (entry.real == "float")


def test_unknown_names_are_refused_naming_the_choices() -> None:
    with pytest.raises(K2GenError, match="controller.*k2_ampc"):
        catalogue.controller("k2_nope")
    with pytest.raises(K2GenError, match="architecture"):
        catalogue.architecture("k2_nope")


def test_a_temporary_entry_is_in_every_list_while_it_lives() -> None:
    entry = catalogue.Architecture("k2_tmp", "copy of k2_ampc", "k2gen.controllers.ampc:make_spec",
                                   "docs/robustness.md", shipped=False)
    with catalogue.temporary_entry(entry):
        assert "k2_tmp_f32" in catalogue.prefixes("float")
        assert "k2_tmp" not in catalogue.shipped_names()
        assert catalogue.controller("k2_tmp").budget is None
        with pytest.raises(K2GenError, match="not yet in the catalogue"), \
                catalogue.temporary_entry(entry):
            pass
    assert "k2_tmp" not in catalogue.prefixes()
    with pytest.raises(K2GenError):
        catalogue.get_spec("k2_tmp")


def test_the_catalogue_reads_without_casadi() -> None:
    import subprocess

    code = ("import sys; from k2gen.controllers import catalogue; catalogue.prefixes(); "
            "print('casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"
