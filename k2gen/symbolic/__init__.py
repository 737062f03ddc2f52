"""CasADi builders, one concern each: guards, dead zone, estimators, control laws."""
