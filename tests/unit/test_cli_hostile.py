"""Hostile arguments and files: one line on stderr, exit 2, nothing heavy imported first.

The property test drives the parser and the commands with generated arguments and file
contents, bounded so that no case starts a long valid run (every case carries at least one
value the commands must refuse), and asserts what the CLI promises: exit code in
{0, 1, 2, 3}, no traceback, one line on stderr for an error.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from k2gen.cli import main

BAD_NUMBERS = ["nan", "inf", "-inf", "-5", "0", "1e999", "abc", "", "0x10", "--", "1,5"]
BAD_ADDRESSES = ["nonsense", "tcp://", "tcp://host", "tcp://host:0", "tcp://host:99999",
                 "http://host:8786", "tcp://[::1:8786", ":8786"]


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


def _assert_one_line_error(code: int, err: str) -> None:
    assert code in (0, 1, 2, 3)
    assert "Traceback" not in err
    if code != 0:
        assert len(err.strip().splitlines()) == 1, err


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(content=st.one_of(st.binary(max_size=300),
                         st.text(max_size=200).map(lambda t: t.encode("utf-16")),
                         st.text(max_size=200).map(lambda t: t.encode("utf-8"))),
       number=st.sampled_from(BAD_NUMBERS), address=st.sampled_from(BAD_ADDRESSES),
       which=st.integers(0, 7), text=st.text(max_size=60))
def test_hostile_input_is_one_line_and_a_known_exit_code(tmp_path_factory, content, number,
                                                         address, which, text) -> None:
    folder = tmp_path_factory.mktemp("hostile")
    csv_file, json_file, toml_file = (folder / n for n in ("log.csv", "c.json", "m.toml"))
    for path in (csv_file, json_file, toml_file):
        path.write_bytes(content)
    out = str(folder / "v.toml")
    cases = [
        ["identify", str(csv_file), "--out", out],
        ["identify", str(csv_file), "--validate", str(folder), "--out", out],
        ["identify", str(csv_file), "--u-max", number, "--out", out],
        ["sil", "--controllers", "k2_ampc", "--calib-file", str(json_file)],
        ["sil", "--plant", text or "{", "--calib", f"gamma={number}", "--controllers", "k2_ampc"],
        ["campaign", "--scheduler", address, "--samples", number],
        ["codegen", "--model", str(folder), "--out", str(folder / "g")],
        ["sil", "--model", str(toml_file), "--controllers", text or ",", "k2_bogus"],
    ]
    code, err = _run(cases[which])
    _assert_one_line_error(code, err)
    assert code == 2, (cases[which], err)


def test_argument_errors_import_no_casadi_scipy_or_dask(tmp_path) -> None:
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"\xff\xfe\x00t\x00_\x00s")
    script = f"""
import sys
from k2gen.cli import main
cases = [["identify", {str(binary)!r}, "--out", "v.toml"],
         ["identify", "x.csv", "--u-max", "nan", "--out", "v.toml"],
         ["identify", {str(binary)!r}, "--regions", "2", "--bands", "8", "--out", "v.toml"],
         ["sil", "--calib-file", {str(binary)!r}], ["campaign", "--scheduler", "nonsense"],
         ["campaign", "--samples", "-5"], ["codegen", "--model", {str(tmp_path)!r}]]
codes = [main(c) for c in cases]
heavy = sorted(m for m in ("casadi", "scipy", "dask", "distributed") if m in sys.modules)
print(codes, heavy)
"""
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120)
    assert res.stdout.strip() == "[2, 2, 2, 2, 2, 2, 2] []", res.stdout + res.stderr
    assert len(res.stderr.strip().splitlines()) == 7, res.stderr
