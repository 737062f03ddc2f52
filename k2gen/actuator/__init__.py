"""The actuator: limits, Hammerstein models (docs/requirements.md §1-2) and the reference plants."""
