"""What an ECU integrator checks; ``make ecu`` (``python -m k2gen ecu``) runs it all.

Strict and cross builds, PIL on an emulated Cortex-M, static checks, MISRA, A2L.
"""
