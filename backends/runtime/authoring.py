"""Service endpoints for authoring tools (laban studio, editors): lint, format, the staff
picture, library sources, robot models for a 3D view, and an optional workspace of files.

    POST /v1/lint     {"text", "filename"?}      -> {"diagnostics": [...]}   (laban lint's engine)
    POST /v1/format   {"text"}                   -> {"text", "changed"}      (laban fmt)
    POST /v1/staff    {"text" | "gesture", "seed"?} -> {"svg", "symbols", "y0", "px_per_s", "duration"}
                      (a text that does not build: {"built": false, "error": {...}}, contract.NotBuilt)
    GET  /v1/gestures/{name}                     -> {"name", "concept", "file", "source"}
    GET  /v1/robots/{name}/urdf                  -> the URDF, mesh URIs pointing at /files
    GET  /v1/robots/{name}/files/{path}          -> a mesh the URDF names
    GET  /v1/workspace, GET|PUT /v1/workspace/files/{path}   (only with a workspace)

Everything here is stateless but the workspace, which exists only when the service was
started with one (``laban studio DIR``): files are read and written inside it only,
``.lab`` only, writes atomic (a temporary file renamed over the old one), and only on an
explicit PUT.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fastapi import Response
from pydantic import BaseModel, ConfigDict, Field

from laban.lang.errors import LabanError

from .contract import Body, ErrorResponse, NotBuilt, json_int, not_built
from .service import ApiError

__all__ = ["Workspace", "register_authoring_routes", "FieldError", "LintRequest", "FormatRequest", "StaffRequest",
           "lint_text", "staff_of", "robot_urdf"]

# Texts have no maxLength: the service's body limit bounds them (413), as for /v1/compile.


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class LintRequest(_Strict):
    text: str = Field(..., description=".lab text")
    filename: str = Field("<studio>", max_length=400, description="the name diagnostics carry")


class FormatRequest(_Strict):
    text: str = Field(..., description=".lab text: one that does not parse is answered 200 with `NotBuilt` "
                                       "(its diagnostics)")


class StaffRequest(Body):
    """Exactly one of ``text`` and ``gesture`` (the document's oneOf; RUN-E103 otherwise)."""

    EXAMPLES = ({"gesture": "hello4"}, {"text": "score nod {\n  pose 400 { head: forward low }\n}\n", "seed": 3})
    ONE_OF = ("text", "gesture")
    text: str = Field(None, description=".lab text (or give `gesture`): a text that does not build is answered "
                                        "200 with `NotBuilt` (its diagnostics)")
    gesture: str = Field(None, description="a library gesture (or give `text`)", json_schema_extra={"x-enum": "gestures"})
    seed: json_int(ge=0, le=2**31 - 1) = Field(0, description="seed of the score's variation blocks")


class SaveRequest(_Strict):
    text: str = Field(..., description="the file's new content")


class DiagnosticOut(BaseModel):
    code: str
    severity: str
    message: str
    line: int | None = None
    col: int | None = None
    end_line: int | None = None
    end_col: int | None = None
    hint: str | None = None


class LintResponse(BaseModel):
    diagnostics: list[DiagnosticOut]


class FormatResponse(BaseModel):
    text: str
    changed: bool


class StaffSymbol(BaseModel):
    column: str
    line: int | None
    col: int | None
    start: float = Field(..., description="[s] on the score's clock")
    end: float


class StaffResponse(BaseModel):
    svg: str
    symbols: list[StaffSymbol]
    y0: float = Field(..., description="SVG y of time 0 (time flows up)")
    px_per_s: float
    duration: float = Field(..., description="[s]")


class GestureSource(BaseModel):
    name: str
    concepts: list[str]
    file: str
    source: str


class WorkspaceListing(BaseModel):
    root: str
    files: list[str]


class WorkspaceFile(BaseModel):
    path: str
    text: str


@dataclass
class Workspace:
    """A folder of .lab files the service may read and (on request) write."""

    root: Path
    files: list[str] = field(default_factory=list)

    @classmethod
    def open(cls, path: str | Path) -> "Workspace":
        p = Path(path).resolve()
        root = p if p.is_dir() else p.parent
        return cls(root)

    def listing(self) -> list[str]:
        return sorted(str(f.relative_to(self.root)) for f in self.root.rglob("*.lab") if ".git" not in f.parts)

    def resolve(self, rel: str) -> Path:
        """``rel`` inside the root and a .lab file, or ValueError saying why not."""
        if not rel.endswith(".lab"):
            raise ValueError("only .lab files can be read or written")
        p = (self.root / rel).resolve()
        if self.root not in p.parents:
            raise ValueError("the path leaves the workspace")
        return p

    def save(self, rel: str, text: str) -> Path:
        """Atomic: write a temporary file beside it, then rename it over the old one."""
        p = self.resolve(rel)
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
                f.write(text)
            if p.exists():
                os.chmod(tmp, p.stat().st_mode & 0o7777)
            os.replace(tmp, p)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return p


def _diag_out(d: Any) -> dict[str, Any]:
    s = d.span
    out = {"code": d.code, "severity": d.severity.value, "message": d.message,
           "line": s.line if s else None, "col": s.col if s else None,
           "end_line": s.end_line if s else None, "end_col": s.end_col if s else None}
    if d.hint:
        out["hint"] = d.hint
    return out


def lint_text(text: str, filename: str) -> dict[str, Any]:
    """Every diagnostic of ``laban lint`` for ``text`` (the language server's analysis)."""
    from laban.lsp.analysis import analyze

    a = analyze(text, filename)
    return {"diagnostics": [_diag_out(d) for d in a.diagnostics]}


def staff_of(score: Any) -> dict[str, Any]:
    from laban.lang.notation.render_svg import Layout, score_to_svg

    layout = Layout()
    svg = score_to_svg(score, layout)
    tm = score.timing
    m = re.search(r'data-y0="([0-9.]+)"', svg)
    symbols = []
    for column, syms in score.columns.items():
        for s in syms:
            symbols.append({"column": column, "line": s.span.line if s.span else None,
                            "col": s.span.col if s.span else None,
                            "start": float(tm.to_seconds(s.start)), "end": float(tm.to_seconds(s.end))})
    return {"svg": svg, "symbols": symbols, "y0": float(m.group(1)) if m else 0.0, "px_per_s": layout.px_per_s,
            "duration": float(tm.to_seconds(score.duration))}


_PACKAGE = re.compile(r'filename="package://([^"]+)"')


def robot_urdf(robot: Any, base: str) -> tuple[str, dict[str, Path]]:
    """The URDF with ``package://`` mesh URIs rewritten to ``base/<n>/<file>`` (served by
    the files endpoint), and the map of those served names to files on disk."""
    from laban.backends.robots.packages import resolve_uri

    text = Path(robot.urdf_path).read_text(encoding="utf-8")
    served: dict[str, Path] = {}

    def sub(m: re.Match) -> str:
        rest = m.group(1)
        path = resolve_uri("package://" + rest, Path(robot.urdf_path))
        if path is None:
            return m.group(0)
        key = f"{len(served)}/{Path(rest).name}"
        served[key] = path
        return f'filename="{base}/{key}"'

    return _PACKAGE.sub(sub, text), served


class FieldError(ApiError):
    """``ApiError`` with the field first (the authoring routes' spelling): 422 unless
    ``status`` says otherwise."""

    def __init__(self, field: str | None, err: LabanError | None = None, code: str = "RUN-E100", message: str = "",
                 hint: str | None = None, status: int = 422):
        super().__init__(status, code, message, field, err, hint)


def _json(body: Any) -> Response:
    return Response(json.dumps(body), media_type="application/json")


def register_authoring_routes(api: Any, svc: Any, *, workspace: Workspace | None = None, errors: dict | None = None,
                              warm: bool = True) -> None:
    """Add the authoring endpoints to the service's FastAPI app ``api``. ``warm``: run a
    first lint now (its imports: not on a keystroke); the service's background start-up
    does it itself."""
    errors = {**(errors or {}), 404: {"model": ErrorResponse, "description": "no such gesture, robot, file or workspace"}}
    if warm:
        lint_text("score warm {\n  pose 500 { head: forward middle }\n}\n", "<warm>")
    _text_routes(api, svc, errors)
    _robot_routes(api, svc, errors)
    _workspace_routes(api, workspace, errors)


def _text_routes(api: Any, svc: Any, errors: dict) -> None:
    """lint, format, staff and a library gesture's source."""

    @api.post("/v1/lint", response_model=LintResponse, responses=errors, summary="laban lint on a score's text")
    async def lint(req: LintRequest) -> Response:
        loop = asyncio.get_running_loop()
        return _json(await loop.run_in_executor(None, lint_text, req.text, req.filename))

    @api.post("/v1/format", response_model=FormatResponse | NotBuilt, responses=errors, summary="laban fmt on a score's text")
    async def format_(req: FormatRequest) -> Response:
        from laban.lang.formatter import format_source

        try:
            out = format_source(req.text, "<studio>")
        except LabanError as e:  # a text that does not parse: its diagnostics, 200 (contract.NotBuilt)
            return Response(not_built(e, "text"), media_type="application/json")
        return _json({"text": out, "changed": out != req.text})

    @api.post("/v1/staff", response_model=StaffResponse | NotBuilt, responses=errors, summary="the score as a Labanotation staff (SVG)")
    async def staff(req: StaffRequest) -> Response:  # exactly one of text and gesture: StaffRequest.ONE_OF
        if req.gesture is not None and svc.library.find(req.gesture) is None:  # not in the document's enum
            raise FieldError("gesture", code="LAB-E022", message=f"no library gesture {req.gesture!r}",
                             hint="GET /v1/gestures lists them")
        try:
            score = svc.score_of(req.text, req.gesture, req.seed, "<studio>")
        except LabanError as e:  # a text that does not build: its diagnostics, 200 (contract.NotBuilt)
            return Response(not_built(e, "text" if req.text is not None else "gesture"), media_type="application/json")
        return _json(staff_of(score))

    @api.get("/v1/gestures/{name}", response_model=GestureSource, responses=errors, summary="a library gesture's source file")
    async def gesture_source(name: str) -> Response:
        found = svc.library.find(name)
        if found is None:
            raise FieldError("name", code="RUN-E110", message=f"no library gesture {name!r}", status=404,
                             hint="GET /v1/gestures lists them")
        path = svc.library.path(name)
        concepts = [c.name for c in svc.engine.index if name in c.gestures]
        return _json({"name": name, "concepts": concepts, "file": path.name, "source": path.read_text(encoding="utf-8")})


def _robot_routes(api: Any, svc: Any, errors: dict) -> None:
    """A robot's URDF (mesh URIs rewritten to the files route) and its mesh files."""
    urdfs: dict[str, tuple[str, dict[str, Path]]] = {}

    def _urdf(name: str) -> tuple[str, dict[str, Path]]:
        from laban.backends.robots import get_robot

        if name not in urdfs:
            if name not in svc.robot_names:
                raise FieldError("name", code="ROB-E001", message=f"unknown robot {name!r}; robots are "
                                 + ", ".join(svc.robot_names), status=404)
            urdfs[name] = robot_urdf(get_robot(svc.robot_ref(name)), f"/v1/robots/{name}/files")
        return urdfs[name]

    @api.get("/v1/robots/{name}/urdf", responses={**errors, 200: {"content": {"application/xml": {}},
                                                                   "description": "the robot's URDF"}},
             summary="a robot's URDF for a 3D view (mesh URIs served by /files)")
    async def urdf(name: str) -> Response:
        return Response(_urdf(name)[0], media_type="application/xml")

    @api.get("/v1/robots/{name}/files/{key:path}", responses={**errors, 200: {"content": {"application/octet-stream": {}},
                                                                               "description": "a mesh file"}},
             summary="a mesh file the robot's URDF names")
    async def urdf_file(name: str, key: str) -> Response:
        path = _urdf(name)[1].get(key)
        if path is None or not path.is_file():
            raise FieldError("key", code="RUN-E110", message=f"{name} has no model file {key!r}", status=404)
        return Response(path.read_bytes(), media_type="application/octet-stream")


def _workspace_routes(api: Any, workspace: Workspace | None, errors: dict) -> None:
    """List, read and (atomically) write the workspace's .lab files; 404 without one."""

    def _ws() -> Workspace:
        if workspace is None:
            raise FieldError(None, code="RUN-E111", message="this service has no workspace",
                             hint="start it with `laban studio DIR` to edit files", status=404)
        return workspace

    @api.get("/v1/workspace", response_model=WorkspaceListing, responses=errors, summary="the workspace's .lab files")
    async def ws_list() -> Response:
        ws = _ws()
        return _json({"root": str(ws.root), "files": ws.listing()})

    file_errors = {**errors, 403: {"model": ErrorResponse, "description": "a path that leaves the workspace or is "
                                                                          "not a .lab file"}}

    @api.get("/v1/workspace/files/{path:path}", response_model=WorkspaceFile, responses=file_errors,
             summary="a workspace file's text")
    async def ws_read(path: str) -> Response:
        ws = _ws()
        try:
            p = ws.resolve(path)
        except ValueError as e:
            raise FieldError("path", code="RUN-E112", message=str(e), status=403)
        if not p.is_file():
            raise FieldError("path", code="RUN-E110", message=f"no file {path!r} in the workspace", status=404)
        return _json({"path": path, "text": p.read_text(encoding="utf-8")})

    @api.put("/v1/workspace/files/{path:path}", response_model=WorkspaceFile, responses=file_errors,
             summary="write a workspace file (atomically)")
    async def ws_write(path: str, req: SaveRequest) -> Response:
        ws = _ws()
        try:
            ws.save(path, req.text)
        except ValueError as e:
            raise FieldError("path", code="RUN-E112", message=str(e), status=403)
        return _json({"path": path, "text": req.text})
