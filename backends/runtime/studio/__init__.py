"""laban studio: a local web app to write a gesture and watch a robot perform it.

The pages (``static/``: plain ES modules, three.js and urdf-loader vendored from the npm
registry with their licenses, no CDN, no build step) talk to the documented service API
only: ``/v1/lint``, ``/v1/format``, ``/v1/staff``, ``/v1/compile``, ``/v1/gesture``,
``/v1/speech``, ``/v1/robots/{name}/urdf``, ``/v1/workspace...``. ``laban serve`` serves
them at ``/studio/``; ``laban studio FILE|DIR`` starts that service on a workspace and
prints the address.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["STATIC", "mount_studio"]

STATIC = Path(__file__).with_name("static")


def mount_studio(api: Any) -> None:
    """Serve the studio's files at ``/studio/`` (and redirect ``/studio`` there)."""
    from fastapi.responses import RedirectResponse
    from fastapi.staticfiles import StaticFiles

    async def studio_root() -> RedirectResponse:
        return RedirectResponse("/studio/")

    api.add_api_route("/studio", studio_root, methods=["GET"], include_in_schema=False)

    api.mount("/studio/", StaticFiles(directory=STATIC, html=True), name="studio")
