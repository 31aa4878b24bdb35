"""``python -m haff ARGS`` (and the ``haff`` script of this package): the haff command
line, the same code as the ``haff`` binary, compiled into the extension."""

import signal
import sys


def main() -> None:
    """Run the command line with ``sys.argv`` and exit with its status."""
    # The Rust code never returns to the interpreter's signal check: let Ctrl-C (SIGINT)
    # end the process at once, as it ends the binary. Files are written atomically, so a
    # run's files and its last checkpoint stay whole.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    from ._haff import cli_main

    sys.exit(cli_main(["haff", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
