"""``python -m shepherd`` and the ``shepherd`` command a wheel installs: the command line of
the Rust binary (``shepherd::cli::main``), run in this process, with the same ``--help``, exit
codes, Ctrl-C handling and outputs."""

import sys

from . import _shepherd


def main() -> None:
    """Runs ``shepherd`` with this process's arguments and exits with its code."""
    sys.stdout.flush()
    sys.exit(_shepherd.cli_main(["shepherd", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
