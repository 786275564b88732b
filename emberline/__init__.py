"""The ``emberline`` command: one entry point over every package's subcommands.

``emberline.cli.main`` builds the parser from each package's ``cli.register(subparsers)``
(cheaply: no OpenCV or Zenoh is imported until a handler runs) and dispatches. ``python -m
emberline`` is the same command.
"""

__all__: list[str] = []
