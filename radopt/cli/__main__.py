"""`python -m radopt.cli`: the radopt command."""

from radopt.cli import main

raise SystemExit(main())
