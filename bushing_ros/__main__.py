"""`python -m bushing_ros <subcommand>`: the `bushing` command line (`cli.main`), its exit code."""

import sys

from .cli import main

sys.exit(main())
