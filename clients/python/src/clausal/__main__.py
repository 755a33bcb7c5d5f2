"""``python -m clausal``: see :mod:`clausal.cli`."""

from .cli import main

raise SystemExit(main())
