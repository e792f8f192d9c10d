"""Allow ``python -m flexpin``."""

from flexpin.cli import main

raise SystemExit(main())
