"""``python -m hybridnn.cli``: the ``hybridnn`` command (its entry point, `main`)."""

import sys

from hybridnn.cli.main import main

sys.exit(main())
