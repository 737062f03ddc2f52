"""k2gen: fixed-step C pressure controllers for the K2 clutch, generated from CasADi."""

__version__ = "0.1.0"
