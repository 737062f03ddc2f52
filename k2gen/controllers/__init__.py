"""Controller specs: estimator + law + dead-zone inverse + guards -> one step function."""

from k2gen.controllers.registry import CONTROLLERS, get_spec

__all__ = ["CONTROLLERS", "get_spec"]
