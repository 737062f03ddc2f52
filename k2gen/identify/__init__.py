"""Identification: logs in, the model file's Hammerstein model fitted, its figures out.

Logs (CSV, MDF4) and test-bench excitations, the compiled simulation of the model file's
plant, the fit (``k2gen identify``) and its report. It sits above :mod:`k2gen.actuator`,
whose models it fits; nothing in the actuator imports it, nor needs matplotlib.
"""
