"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) from files shipped in the package.

The scripts and styles are vendored from the npm packages ``swagger-ui-dist`` and
``redoc`` with their licenses (``static/VENDORED.md`` names the versions, their
checksums and how to refresh them): no page loads anything from the network, so the
documentation works on an offline robot.

The pages are static and hold no data of the service, so they need no token; the
document they show (``/openapi.json``) does. When it answers 401 the page asks for the
token once (kept in the tab's ``sessionStorage``) and Swagger UI then sends it with
"Try it out".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["STATIC", "ASSETS_PREFIX", "PUBLIC", "mount_docs"]

STATIC = Path(__file__).with_name("static")
ASSETS_PREFIX = "/docs/assets"
PUBLIC = ("/docs", "/redoc", ASSETS_PREFIX + "/")

_LOAD = """
async function labanSpec() {
  let token = sessionStorage.getItem("laban-token") || "";
  for (;;) {
    const r = await fetch(%(spec)s, {headers: token ? {Authorization: "Bearer " + token} : {}});
    if (r.ok) return [await r.json(), token];
    if (r.status !== 401) throw new Error(%(spec)s + " answered " + r.status);
    token = window.prompt("This laban service needs its bearer token:");
    if (token === null) throw new Error("no token given");
    sessionStorage.setItem("laban-token", token.trim());
    token = token.trim();
  }
}
function labanFail(e) {
  document.getElementById("ui").textContent = "Cannot show the API document: " + e.message;
}
"""

_SWAGGER = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>%(title)s - Swagger UI</title>
<link rel="icon" type="image/png" href="%(assets)s/swagger-ui/favicon-32x32.png">
<link rel="stylesheet" href="%(assets)s/swagger-ui/swagger-ui.css"></head>
<body><div id="ui"></div>
<script src="%(assets)s/swagger-ui/swagger-ui-bundle.js"></script>
<script>%(load)s
labanSpec().then(([spec, token]) => {
  const ui = SwaggerUIBundle({spec, dom_id: "#ui", deepLinking: true, persistAuthorization: false,
                              presets: [SwaggerUIBundle.presets.apis], layout: "BaseLayout"});
  if (token) ui.authActions.authorize({bearer: {name: "bearer", schema: {type: "http", scheme: "bearer"}, value: token}});
  window.ui = ui;
}).catch(labanFail);
</script></body></html>
"""

_REDOC = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>%(title)s - ReDoc</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>body { margin: 0; }</style></head>
<body><div id="ui"></div>
<script src="%(assets)s/redoc/redoc.standalone.js"></script>
<script>%(load)s
labanSpec().then(([spec]) => Redoc.init(spec, {}, document.getElementById("ui"))).catch(labanFail);
</script></body></html>
"""


def _page(template: str, title: str, spec_url: str) -> str:
    import html
    import json

    fill = {"title": html.escape(title), "assets": ASSETS_PREFIX, "spec": json.dumps(spec_url)}
    return template % dict(fill, load=_LOAD % fill)


def mount_docs(api: Any, spec_url: str = "/openapi.json") -> None:
    """Add ``/docs``, ``/redoc`` and the vendored assets to the FastAPI app ``api``
    (created with ``docs_url=None, redoc_url=None``)."""
    from fastapi.responses import HTMLResponse
    from starlette.staticfiles import StaticFiles

    swagger = _page(_SWAGGER, api.title, spec_url).encode()
    redoc = _page(_REDOC, api.title, spec_url).encode()

    @api.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return HTMLResponse(swagger)

    @api.get("/redoc", include_in_schema=False)
    async def redoc_page() -> HTMLResponse:
        return HTMLResponse(redoc)

    api.mount(ASSETS_PREFIX, StaticFiles(directory=STATIC), name="docs-assets")
