"""Subcommands of the ``citf`` console script, one module each."""
