"""The README's own-valve walk-through, line by line, on a two-region valve unlike the thesis's.

The commands are read from the README's code block, so that the text and the test cannot part;
the test changes only what makes them this valve's and short: ``--regions 2 --p-max 35``,
one controller, 8 campaign samples on one worker, folders in a temporary directory.
"""

from __future__ import annotations

import json
import re
import shlex
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from k2gen.actuator.model import FirstOrderRegion, HammersteinModel, Limits
from k2gen.actuator.plant import Perturbations, Plant
from k2gen.cli import main
from k2gen.identify.excitation import current_ramp, current_steps, plant_log, random_staircase
from k2gen.identify.logs import write_mdf

README = Path(__file__).resolve().parents[2] / "README.md"
PREFIX = ".venv/bin/python -m k2gen "
#: two regions (the thesis's valves have one or three), its own dead zones and poles, a delay
#: and a lag, P_max 35 bar
VALVE = HammersteinModel("two-region", (FirstOrderRegion(300.0, 0.96, 0.0016, p_upper_bar=12.0),
                                        FirstOrderRegion(330.0, 0.94, 0.0028)),
                         Limits(1000.0, 35.0, 1e-3), delay_samples=1, lag_s=2e-3)


def readme_commands() -> list[list[str]]:
    """The k2gen command lines of the README's section "Your own valve", continuations joined."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Your own valve"):]
    block = section[section.index("```sh\n") + 6:section.index("```", section.index("```sh") + 5)]
    joined = re.sub(r"\\\n\s*", " ", block)
    return [shlex.split(line[len(PREFIX):], comments=True) for line in joined.splitlines()
            if line.startswith(PREFIX)]


def _this_valve(argv: list[str], worst_json: str | None) -> list[str]:
    argv = ["2" if a == "3" and argv[i - 1] == "--regions" else a for i, a in enumerate(argv)]
    argv = [worst_json if a == "<JSON>" else a for a in argv]
    argv = ["8" if i and argv[i - 1] == "--samples" else a for i, a in enumerate(argv)]
    extra = {"identify": ["--p-max", "35"], "campaign": ["--workers", "1", "--quiet"]}
    if argv[0] in ("codegen", "sil", "campaign") and "--controllers" not in argv:
        extra.setdefault(argv[0], []).extend(["--controllers", "k2_ampc"])
    return argv + extra.get(argv[0], [])


@pytest.mark.slow
def test_the_readme_walk_through_on_a_valve_of_ones_own(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bench = Perturbations(noise_sigma_bar=0.05, quant_step_bar=0.01)
    steps = np.concatenate([current_steps(1e-3), random_staircase(1e-3, seed=2)])
    for name, u, seed in (("bench_steps.mf4", steps, 5), ("bench_ramp.mf4",
                                                          current_ramp(1e-3), 6)):
        log = plant_log(Plant(VALVE, replace(bench, seed=seed)), u, name)
        write_mdf(tmp_path / name, log.t_s, {"u_ma": log.u_ma, "p_bar": log.p_bar})
    commands = readme_commands()
    assert [c[0] for c in commands] == ["identify", "codegen", "sil", "campaign", "sil"]
    worst = None
    for argv in commands:
        if "<JSON>" in argv:
            summary = (tmp_path / argv_value(commands[3], "--out") / "summary.md").read_text()
            row = next(line for line in summary.splitlines()
                       if line.startswith("| k2_ampc | ") and '"base"' in line)
            worst = re.search(r"`(\{.*\})`", row).group(1)
            cells = [c.strip() for c in row.split("|")]
            level, overshoot = cells[2], float(cells[3])
        code = main(_this_valve(argv, worst))
        out = capsys.readouterr().out
        if argv is commands[-1]:  # the replay: the campaign's run, figures and verdict
            assert json.loads(worst)["base"] == "my_valve"
            line = next(r for r in out.splitlines()
                        if r.startswith(f"| k2_ampc | my_valve campaign plant | {level} |"))
            assert float(line.split("|")[4]) == pytest.approx(overshoot, abs=0.05)
            assert code == (1 if "FAIL" in line else 0)
        else:
            assert code == 0, argv
        if argv[0] == "sil":
            assert re.search(r"Verdict: \d+ of \d+ judged steps pass", out)
    assert "two-region" not in (tmp_path / "my_valve.toml").read_text()  # the file's stem
    assert (tmp_path / "generated_my_valve" / "k2_ampc" / "k2_ampc.h").is_file()
    assert (tmp_path / "out" / "sil" / "my_valve" / "summary.md").is_file()


def argv_value(argv: list[str], option: str) -> str:
    return argv[argv.index(option) + 1]


def test_the_readme_block_is_the_walk_through(tmp_path, monkeypatch) -> None:
    """Fast: the README's lines are the five commands, in order, and the parser takes them."""
    from k2gen.cli import make_parser

    monkeypatch.chdir(tmp_path)
    for name in ("bench_steps.mf4", "bench_ramp.mf4", "my_valve.toml"):
        (tmp_path / name).write_text("x")  # the parser checks that input files exist
    commands = readme_commands()
    assert [c[0] for c in commands] == ["identify", "codegen", "sil", "campaign", "sil"]
    parser = make_parser()
    for argv in commands:
        parser.parse_args(_this_valve(argv, "{}"))
