"""``python -m coopdyn`` runs the ``coopdyn`` command."""

from coopdyn.cli import main

raise SystemExit(main())
