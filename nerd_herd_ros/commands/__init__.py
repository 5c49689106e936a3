"""Subcommands of the ``nerd_herd`` command line (see :mod:`nerd_herd_ros.cli`)."""
