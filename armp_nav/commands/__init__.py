"""Subcommands of ``armp-nav``; see :mod:`armp_nav.cli`."""
