"""`laban studio [FILE|DIR]`: the gesture service with the studio's workspace, on loopback."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from urllib.parse import quote, urlencode

__all__ = ["register", "studio_url"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("studio", help="write a gesture and watch the robot perform it, in the browser")
    p.add_argument("path", nargs="?", default=".", metavar="FILE|DIR",
                   help="a .lab file or a folder of them (the workspace; default: the current folder)")
    p.add_argument("--robot", "-r", default="pepper", help="bundled robot name or a robot.toml path (default pepper)")
    p.add_argument("--port", type=int, default=8710, help="port on 127.0.0.1 (default 8710)")
    p.add_argument("--token-file", metavar="F", help="require this bearer token (default: $LABAN_TOKEN if set; the page asks for it)")
    p.set_defaults(handler=cmd_studio)


def studio_url(port: int, robot: str, file: str | None) -> str:
    q = {"robot": robot}
    if file:
        q["file"] = file
    return f"http://127.0.0.1:{port}/studio/?{urlencode(q, quote_via=quote)}"


def cmd_studio(args: argparse.Namespace) -> int:
    from laban.backends.robots import get_robot
    from laban.lang.sources import looks_like_path

    path = Path(args.path)
    if not path.exists():
        print(f"laban studio: {path}: no such file or folder", file=sys.stderr)
        return 2
    if path.is_file() and path.suffix != ".lab":
        print(f"laban studio: {path}: not a .lab file", file=sys.stderr)
        return 2
    robot = get_robot(args.robot)  # a clear error (exit 2) for an unknown robot, before the server starts
    is_path = looks_like_path(args.robot, ".toml")  # get_robot's rule: then it is served by its path
    import uvicorn

    from laban.backends.runtime.auth import load_token
    from laban.backends.runtime.server import ServiceConfig, create_app

    token = load_token(args.token_file)
    root = path.resolve() if path.is_dir() else path.resolve().parent
    app = create_app(ServiceConfig(workspace=str(root), robots=(str(Path(args.robot).resolve()),) if is_path else (),
                                   token=token))
    print(f"laban studio: {studio_url(args.port, robot.name, path.name if path.is_file() else None)}  "
          f"(workspace {root}{'; token required: the page asks for it' if token else ''}; Ctrl-C to stop)",
          file=sys.stderr, flush=True)
    uvicorn.run(app, host="127.0.0.1", port=args.port, log_level="warning")
    return 0
