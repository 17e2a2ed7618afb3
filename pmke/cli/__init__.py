"""The command line (the top layer): it composes planning with the replay and plots of :mod:`pmke_viz`.
``main`` has the subcommands, ``sweep`` those of sweeps and tuning, ``viz`` those of replay and plot."""

from pmke.cli.main import main

__all__ = ["main"]
