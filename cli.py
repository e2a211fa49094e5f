"""The ``laban`` command: a thin layer where each subcommand calls one library function.

Exit codes: 0 ok, 1 findings or failed checks, 2 usage or syntax errors (3 is reserved
for an internal error, which prints one line; set LABAN_DEBUG=1 for the traceback).

Subcommands live beside the code they drive, each in a ``commands`` module that defines
``register(subparsers)``; handlers import heavy libraries (placo, mujoco, gensim) only
when they run, so ``laban fmt`` and ``laban lint`` start fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

__all__ = ["main", "EXIT_OK", "EXIT_FINDINGS", "EXIT_USAGE"]

EXIT_OK = 0
EXIT_FINDINGS = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

# The modules that register subcommands and the subcommands each registers; the order is
# the order of `laban --help`. `laban CMD ...` imports CMD's module only (a fresh `laban
# fmt --check` imports none of the engine's, robots' or service's command modules and
# what they import); `laban`, `laban --help` and an unknown command build the whole parser.
# tests/test_cli_lang.py checks the table against what the modules register.
COMMANDS: dict[str, tuple[str, ...]] = {
    "laban.lang.commands": ("fmt", "lint", "check", "import", "export", "explain"),
    "laban.stdlib_gestures.commands": ("library", "say", "eval-engine"),
    "laban.backends.commands": ("robots", "compile"),
    "laban.backends.verify.commands": ("verify", "render-motion"),
    "laban.lang.notation.commands": ("notate", "render", "distance", "cluster", "plot"),
    "laban.backends.runtime.commands": ("serve", "edge", "perform"),
    "laban.lsp.commands": ("lsp",),
    "laban.backends.naoqi_sim.commands": ("naoqi-sim",),
    "laban.backends.runtime.studio.commands": ("studio",),
}
COMMAND_MODULES: tuple[str, ...] = tuple(COMMANDS)


# Optional packages and the extra that brings them (pyproject [project.optional-dependencies]).
_OPTIONAL = {"fastapi": "serve", "uvicorn": "serve", "httptools": "serve", "imageio": "media",
             "imageio_ffmpeg": "media", "cairosvg": "media", "pygls": "lsp", "lsprotocol": "lsp", "rosbags": "ros",
             "qi": "naoqi"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 on usage errors: keep that
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The `laban` parser; given the command line, only with the subcommand it names
    (when it names one)."""
    parser = _Parser(prog="laban", description="Labanotation gestures for robots.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    first = argv[0] if argv else None
    modules = [m for m, cmds in COMMANDS.items() if first in cmds] or COMMAND_MODULES
    for mod_name in modules:
        importlib.import_module(mod_name).register(sub)
    return parser


def _version() -> str:
    from laban import __version__

    return f"laban {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    from laban.lang.errors import LabanError

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.handler(args) or 0)
    except LabanError as e:
        print(str(e), file=sys.stderr)
        return EXIT_USAGE if any(d.code.startswith("LAB-E0") for d in e.diagnostics) else getattr(e, "exit_code", EXIT_USAGE)
    except ModuleNotFoundError as e:
        extra = _OPTIONAL.get((e.name or "").split(".")[0])
        if extra is None:
            if os.environ.get("LABAN_DEBUG"):
                raise
            print(f"laban: internal error: {e} (set LABAN_DEBUG=1 for the traceback)", file=sys.stderr)
            return EXIT_INTERNAL
        print(f"laban {args.command}: needs the optional package '{e.name}'; install it with "
              f"pip install 'laban[{extra}]'", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as e:  # a bug in laban, not bad input
        if os.environ.get("LABAN_DEBUG"):
            raise
        print(f"laban: internal error: {type(e).__name__}: {e} (set LABAN_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
