"""The docs name only what exists: paths, make targets, CLI options, Python names, sections."""

from __future__ import annotations

from pathlib import Path

import pytest

from k2gen.cli.parser import make_parser
from tests.doc_check import (
    REPO,
    check_doc,
    check_files,
    cli_options,
    doc_paths,
    find_cites,
    make_targets,
    module_basenames,
)


def test_the_docs_checked_include_readme_docs_and_the_guide() -> None:
    names = {str(p.relative_to(REPO)) for p in doc_paths()}
    assert {"README.md", "docs/requirements.md", "docs/tuning.md",
            "generated/README.md"} <= names
    assert not any(n.startswith("docs/history/") for n in names)


def test_the_docs_name_only_what_exists() -> None:
    problems = check_files(doc_paths())
    assert problems == {}, "\n".join(f"{f}: {p}" for f, ps in problems.items() for p in ps)


def test_section_cites_in_code_and_tests_exist() -> None:
    files = [*REPO.glob("k2gen/**/*.py"), *REPO.glob("tests/**/*.py"),
             *REPO.glob("templates/*.jinja"), REPO / "Makefile", REPO / "pyproject.toml"]
    # this file's stale page cites missing sections on purpose
    problems = {str(f.relative_to(REPO)): find_cites(f.read_text(encoding="utf-8"))
                for f in files if f != Path(__file__).resolve()}
    assert {f: p for f, p in problems.items() if p} == {}


@pytest.fixture(scope="module")
def context() -> dict:
    return {"root": REPO, "targets": make_targets(), "options": cli_options(make_parser()),
            "basenames": module_basenames()}


FRESH = """# A page

See `k2gen/actuator/model.py`, [the requirements](requirements.md), `docs/img/estimators_*.png`
and `generated/<prefix>/<prefix>.h`. Run `make sil-test`, then

```sh
.venv/bin/python -m k2gen sil --controllers k2_ampc \\
    --calib gamma=0.1
make codegen
```

`identify` reads `--time`; `k2gen.actuator.model.time_optimal_rise_s`, `sx_c.statement_kind`,
`mmpc_table.py`, `valgrind --toggle-collect=x` and `a2ltool --strict` are fine, and so is
docs/requirements.md §7, docs/requirements.md §5.1 and
[docs/tuning.md](tuning.md) §1.
"""

STALE = """# A stale page

`k2gen/actuator/gone.py`, [a link](nowhere.md), `docs/img/none_*.png`,
`../outside/NOTES.md`, `../../outside/PLAN.md`.
Run `make nothing-here`; `python -m k2gen sil --preset-gone thesis`; `k2gen frobnicate`;
`--no-such-option`; `k2gen.sil.metrics.no_such_name`, `k2gen.no_such_module`,
`sx_c.no_such_function`; docs/requirements.md §99, docs/model-file.md §7,
[docs/tuning.md](tuning.md) §9 and docs/no-such-page.md §1.
"""


def test_the_checker_passes_a_page_that_names_what_exists(context) -> None:
    assert check_doc(REPO / "docs" / "fresh.md", FRESH, **context) == []


def test_the_checker_names_every_stale_reference(context) -> None:
    found = check_doc(REPO / "docs" / "stale.md", STALE, **context)
    assert found == [
        "path k2gen/actuator/gone.py",
        "path docs/img/none_*.png",
        "path docs/no-such-page.md",
        "path ../outside/NOTES.md",
        "path outside the repository ../../outside/PLAN.md",
        "link nowhere.md",
        "make target nothing-here",
        "option --preset-gone of k2gen sil",
        "k2gen command frobnicate",
        "option --no-such-option",
        "python name k2gen.sil.metrics.no_such_name",
        "python name k2gen.no_such_module",
        "python name sx_c.no_such_function",
        "cite docs/requirements.md §99",
        "cite docs/model-file.md §7",
        "cite docs/tuning.md §9",
        "cite docs/no-such-page.md §1",
    ]


def test_a_removed_make_target_is_found(tmp_path: Path) -> None:
    makefile = tmp_path / "Makefile"
    makefile.write_text("X := 1\nbuild: venv\n\techo\nvenv:\n", encoding="utf-8")
    assert make_targets(makefile) == {"build", "venv"}


def test_every_make_target_is_in_the_readme_table() -> None:
    import re

    targets = re.findall(r"^([a-z][a-z-]*):", (REPO / "Makefile").read_text(), re.MULTILINE)
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    missing = [t for t in targets if f"| `make {t}` |" not in readme]
    assert targets and missing == []
