"""Controller specs: the catalogue of architectures, each a front end and a law."""

from k2gen.controllers.catalogue import controller, get_spec, prefixes

__all__ = ["controller", "get_spec", "prefixes"]
