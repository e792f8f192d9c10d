"""``python -m flexpin`` and the ``flexpin`` command: signals are handled before the heavy imports.

The handlers of :mod:`flexpin.base.interrupt` are installed first (``import flexpin`` itself is light:
its public names load on first use), and while numpy, Pinocchio and matplotlib are imported a SIGINT
or SIGTERM is only recorded: the command then ends at its start with 130 or 143, and nothing is written.
"""

from flexpin.base import interrupt

interrupt.install(starting=True)

from flexpin.cli import main  # noqa: E402  (after the handlers, on purpose)

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
