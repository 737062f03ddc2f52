"""docs/mmpc.md's confirmation of a scheduled slew bound: what a candidate loses is named."""

from __future__ import annotations

from k2gen.studies.mmpc_tuning import FIGURES, confirmation_lines

DEFAULT = (99.21, 95.49, 98.59, 51.37, 48.61, 71.18, 198.0)


def test_a_candidate_that_is_less_quiet_does_not_become_the_default() -> None:
    louder = (99.30, 95.60, 98.55, 51.58, 48.81, 71.07, 204.0)
    lines = confirmation_lines(["faster"], {"default": DEFAULT, "faster": louder})
    assert len(lines[0].split("|")) == len(FIGURES) + 4  # tuning, figures, corners
    assert lines[-1] == ("- faster: loses standard quiet %, hydraulics quiet %, so the default "
                         "keeps k2_cmpc's slew bound for all ten (§9's activity is not traded "
                         "for a few passed steps).")


def test_a_candidate_that_loses_nothing_is_named_a_candidate() -> None:
    better = (*DEFAULT[:-1], DEFAULT[-1] + 1)
    lines = confirmation_lines(["b", "same"], {"default": DEFAULT, "b": better,
                                               "same": DEFAULT})
    assert lines[-2] == "- b: passes more and loses nothing here: a candidate for the default."
    assert lines[-1] == "- same: the same figures as the default, which stays."
