"""Software in the loop: closed loop, scenarios, metrics, the ``make sil-test`` suite, report.

Scenarios are SPEC.md section 4, metrics section 3.
"""
