"""Entry point for ``python -m k2gen``."""

from k2gen.cli import main

raise SystemExit(main())
