"""Subcommands of the ``xbar`` command line, one module per group."""
