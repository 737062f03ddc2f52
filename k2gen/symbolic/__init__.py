"""CasADi builders, one concern each: guards, estimators, control laws."""
