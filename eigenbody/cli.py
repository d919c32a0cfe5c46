"""The ``eigenbody`` command line.

Each sub-command lives in its own module under :mod:`eigenbody.commands`,
which defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
Bad input (:class:`capture.EigenbodyError`) prints one red line and exits 2,
with no traceback; set ``EIGENBODY_DEBUG=1`` to see it anyway.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from capture import EigenbodyError

__all__ = ["main", "build_parser"]


def _command_modules():
    import eigenbody.commands as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        yield importlib.import_module(f"eigenbody.commands.{info.name}")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The full parser; with ``command`` given, only that sub-command's options are built.

    Building every sub-command's options means reading every stage's parameter
    dataclass, so ``main`` builds only the one that was asked for.
    """
    from eigenbody import __version__

    parser = argparse.ArgumentParser(
        prog="eigenbody",
        description="Calibrated multi-camera silhouettes -> voxels -> body parts and skeleton.",
    )
    parser.add_argument("--version", action="version", version=f"eigenbody {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        if command is None or command == mod.NAME:
            mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _requested_command(argv: list[str]) -> str | None:
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def _fail(msg: str) -> int:
    red, reset = ("\033[31m", "\033[0m") if sys.stderr.isatty() else ("", "")
    print(f"{red}eigenbody: error: {msg}{reset}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_requested_command(argv) or "")
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 1
    try:
        return int(args._run(args) or 0)
    except EigenbodyError as exc:
        if os.environ.get("EIGENBODY_DEBUG"):
            raise
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail("interrupted")
    except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
        if os.environ.get("EIGENBODY_DEBUG"):
            raise
        return _fail(f"{exc.filename}: {exc.strerror}")
