"""The ``hybridnn`` command line (the top layer)."""

from hybridnn.cli.main import main

__all__ = ["main"]
