"""The actuator: limits, Hammerstein models (SPEC.md sections 1-2) and the reference plants."""
