"""`python -m msg_adapters.cli`: the same as the `clutch-sim` command."""

import sys

from msg_adapters.cli.main import main

sys.exit(main())
