"""``python -m knotlab``: the ``knotlab`` command."""

from .cli import main

raise SystemExit(main())
