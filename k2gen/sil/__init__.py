"""Software in the loop: closed loop, scenarios, metrics, the ``make sil-test`` suite, report.

Scenarios are docs/requirements.md §4, metrics §3.
"""
