"""The ``youbot-logs`` command line: the only package that uses argparse and rich.

Layout (one module per command, each a thin layer over the libraries below it):

- :mod:`~youbot_logs.cli.main`: ``main(argv)`` / ``run()``, known errors to one line;
- :mod:`~youbot_logs.cli.parser`: every subcommand's options and help;
- :mod:`~youbot_logs.cli.codes`: exit codes;
- ``record``, ``replay`` (+ ``replay_many``), ``view``, ``info``, ``export``, ``recover``,
  ``compare``, ``campaign``, ``config``: one module per command;
- :mod:`~youbot_logs.cli.common`, :mod:`~youbot_logs.cli.terminal`,
  :mod:`~youbot_logs.cli.serve`: JSON printing, one-line messages, ``--serve``.
"""

from youbot_logs.cli.codes import (
    EXIT_DIFF,
    EXIT_ERROR,
    EXIT_INTERRUPTED,
    EXIT_LOST,
    EXIT_OK,
    EXIT_USAGE,
)
from youbot_logs.cli.main import main, run
from youbot_logs.cli.parser import build_parser

__all__ = [
    "EXIT_DIFF",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_LOST",
    "EXIT_OK",
    "EXIT_USAGE",
    "build_parser",
    "main",
    "run",
]
