"""docs/mmpc.md's confirmation of a scheduled slew bound: what a candidate loses is named."""

from __future__ import annotations

from k2gen.studies.mmpc_tuning import FIGURES, confirmation_lines

DEFAULT = (99.21, 95.49, 98.59, 51.37, 48.61, 71.18, 198.0, 264.0)


def test_a_candidate_that_is_less_quiet_does_not_become_the_default() -> None:
    louder = (99.30, 95.60, 98.55, 51.58, 48.81, 71.07, 204.0, 264.0)
    lines = confirmation_lines(["faster"], {"default": DEFAULT, "faster": louder})
    assert len(lines[0].split("|")) == len(FIGURES) + 4  # tuning, figures, corners
    assert lines[3] == "| faster | 99.30 | 95.60 | 98.55 | 51.58 | 48.81 | 71.07 | 204 / 264 |"
    assert lines[-1] == ("- faster: loses standard quiet %, hydraulics quiet %, so the default "
                         "keeps k2_cmpc's slew bound for all ten (§9's activity is not traded "
                         "for a few passed steps).")


def test_a_candidate_that_loses_nothing_is_named_a_candidate() -> None:
    better = (*DEFAULT[:-2], DEFAULT[-2] + 1, DEFAULT[-1])
    lines = confirmation_lines(["b", "same"], {"default": DEFAULT, "b": better,
                                               "same": DEFAULT})
    assert lines[-2] == "- b: passes more and loses nothing here: a candidate for the default."
    assert lines[-1] == "- same: the same figures as the default, which stays."


def test_the_figures_count_each_verdict_in_its_own_column() -> None:
    from k2gen.studies.mmpc_tuning import VERDICTS, figures_of, run_verdicts

    row = {"reachable": True, "passed": True, "stable": False, "leak_ok": True,
           "activity_ok": True}
    assert VERDICTS == ("§7", "§7 + §8", "quiet")
    assert run_verdicts([row, {**row, "reachable": False}]) == [(True, False, True)]
    stable = run_verdicts([{**row, "stable": True, "activity_ok": False}])
    figures = figures_of({"standard": run_verdicts([row]) + stable, "hydraulics": stable},
                         stable + run_verdicts([row]))
    assert figures == (100.0, 50.0, 50.0, 100.0, 100.0, 0.0, 1.0, 2.0)
