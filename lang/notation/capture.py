"""Skeleton captures: readers for the Kinect v2 CSV and for generic CSV/.npy files.

A :class:`Capture` is a sequence of frames, each the 3D position of named joints, with
NaN where a joint was not seen. Readers never raise on dirty rows: a truncated last line,
non-numeric fields, NaN, joints the sensor did not track, timestamps out of order each
become a :class:`~laban.lang.errors.Diagnostic` (codes ``LAB-I2xx``) and the row or
sample is dropped or masked. Only input with nothing usable left raises
:class:`~laban.lang.errors.LabanError`.

Joint names are the Kinect v2 ``JointType`` names in snake case (``shoulder_left``,
``spine_shoulder``, ...); other capture systems map their names onto these with a
mapping file (see :func:`read_generic`).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.spans import Span

__all__ = [
    "KINECT_JOINTS",
    "NOTATION_JOINTS",
    "Capture",
    "read_capture",
    "read_kinect_csv",
    "read_generic",
    "load_mapping",
]

KINECT_JOINTS: tuple[str, ...] = (
    "spine_base", "spine_mid", "neck", "head",
    "shoulder_left", "elbow_left", "wrist_left", "hand_left",
    "shoulder_right", "elbow_right", "wrist_right", "hand_right",
    "hip_left", "knee_left", "ankle_left", "foot_left",
    "hip_right", "knee_right", "ankle_right", "foot_right",
    "spine_shoulder", "hand_tip_left", "thumb_left", "hand_tip_right", "thumb_right",
)
"""Kinect v2 JointType order (the column order of the Kinect CSV)."""

NOTATION_JOINTS: tuple[str, ...] = (
    "head", "neck", "spine_shoulder", "spine_mid", "spine_base", "hip_left", "hip_right",
    "shoulder_left", "elbow_left", "wrist_left", "shoulder_right", "elbow_right", "wrist_right",
)
"""The joints notation looks at (a mapping file needs the ones it has of these)."""

# Tracking states of the Kinect SDK.
NOT_TRACKED, INFERRED, TRACKED = 0, 1, 2

# Timestamp units tried in turn: the first giving a plausible frame rate wins.
_TIME_UNITS: tuple[tuple[str, float], ...] = (
    ("s", 1.0), ("ms", 1e-3), ("ticks", 1e-7), ("us", 1e-6), ("ns", 1e-9),
)


@dataclass
class Capture:
    """Joint positions over time.

    ``times`` [s] from the first frame, shape (T,); ``positions`` [capture units, usually
    m], shape (T, J, 3), NaN where a joint is missing; ``joints`` names the J joints;
    ``state`` the Kinect tracking state (T, J) when known. ``left_handed`` marks a capture
    frame that is left-handed (Unity, some mocap tools): the body frame is then mirrored.
    """

    times: np.ndarray
    positions: np.ndarray
    joints: tuple[str, ...]
    source: str = "<capture>"
    state: np.ndarray | None = None
    left_handed: bool = False
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    def joint(self, name: str) -> np.ndarray | None:
        """(T, 3) positions of one joint, or None when the capture lacks it."""
        try:
            return self.positions[:, self.joints.index(name), :]
        except ValueError:
            return None


def _diag(code: str, sev: Severity, msg: str, file: str, line: int | None = None, hint: str | None = None,
          **extra) -> Diagnostic:
    span = Span(file, line, 1, line, 2) if line is not None else None
    return Diagnostic(code, sev, msg, span, hint, dict(extra))


def _error(code: str, msg: str, file: str, hint: str | None = None) -> LabanError:
    return LabanError(_diag(code, Severity.ERROR, msg, file, hint=hint))


def read_capture(path: str | Path, mapping: str | Path | Mapping | None = None, *, fps: float | None = None) -> Capture:
    """Read any supported capture: Kinect v2 CSV (no mapping) or generic CSV/.npy with a mapping."""
    p = Path(path)
    if not p.exists():
        raise _error("LAB-I201", f"capture file not found: {p}", str(p))
    if mapping is not None or p.suffix.lower() in (".npy", ".npz"):
        return read_generic(p, mapping, fps=fps)
    return read_kinect_csv(p, fps=fps)


def _guess_time_scale(raw: np.ndarray) -> tuple[str, float] | None:
    d = np.diff(raw)
    d = d[d > 0]
    if d.size == 0:
        return None
    med = float(np.median(d))
    for unit, scale in _TIME_UNITS:
        if 4.0 <= 1.0 / (med * scale) <= 400.0:
            return unit, scale
    return None


def _times_from_raw(raw: np.ndarray | None, n: int, fps: float | None, file: str,
                    diags: list[Diagnostic], unit: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Seconds from the first frame, and the index of the frames kept (in time order,
    duplicates and backward steps dropped)."""
    keep = np.arange(n)
    if raw is None or fps:
        rate = fps or 30.0
        if raw is None and not fps:
            diags.append(_diag("LAB-I207", Severity.NOTE, "no timestamps: assuming 30 frames per second", file,
                               hint="pass --fps (or `fps` in the mapping file) to set the frame rate"))
        return np.arange(n) / rate, keep
    scale = dict(_TIME_UNITS).get(unit or "", None)
    if scale is None:
        guess = _guess_time_scale(raw)
        if guess is None:
            diags.append(_diag("LAB-I207", Severity.WARNING, "timestamps give no usable frame rate: assuming 30 fps",
                               file, hint="pass --fps to set the frame rate"))
            return np.arange(n) / 30.0, keep
        scale = guess[1]
    # Drop frames whose time does not increase (clock glitches, duplicated rows).
    ok = np.ones(n, dtype=bool)
    last = -math.inf
    for i, t in enumerate(raw):
        if not t > last:
            ok[i] = False
        else:
            last = t
    if not ok.all():
        diags.append(_diag("LAB-I205", Severity.WARNING,
                           f"{int((~ok).sum())} frame(s) with a timestamp not after the previous one dropped", file))
    keep = keep[ok]
    t = (raw[ok] - raw[ok][0]) * scale
    return t, keep


def _fast_rows(lines: list[str], width: int) -> np.ndarray | None:
    """All rows at once when every line is a full numeric row (the usual case; numpy's
    C parser, several times faster than converting field by field); None sends the
    file down the careful line-by-line path with its diagnostics."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy warns on an input with no rows
            a = np.loadtxt(lines, delimiter=",", usecols=range(width), ndmin=2, comments="#")
    except (ValueError, IndexError):  # a header, short row, empty or non-numeric field
        return None
    return a if len(a) else None


def read_kinect_csv(path: str | Path, *, fps: float | None = None) -> Capture:
    """Read a Kinect v2 skeleton CSV: each row a timestamp, then 25 joints x (x, y, z,
    tracking state) in :data:`KINECT_JOINTS` order. Timestamps may be in 100 ns ticks,
    us, ms or s (guessed from the frame spacing)."""
    p = Path(path)
    file = str(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise _error("LAB-I201", f"cannot read capture {file}: {e.strerror or e}", file) from None
    diags: list[Diagnostic] = []
    width = 1 + 4 * len(KINECT_JOINTS)
    rows: list[list[float]] = []
    lines: list[int] = []
    bad: list[int] = []
    all_lines = text.splitlines()
    fast = _fast_rows(all_lines, width)
    last = max((i for i, ln in enumerate(all_lines, start=1) if ln.strip()), default=0)
    for lineno, line in enumerate(all_lines if fast is None else (), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.rstrip(",").split(",")
        if len(parts) < width:
            bad.append(lineno)
            kind = "truncated last" if lineno == last else "short"
            diags.append(_diag("LAB-I202", Severity.WARNING,
                               f"{kind} row with {len(parts)} of {width} fields dropped", file, lineno))
            continue
        try:
            vals = [float(x) if x.strip() else math.nan for x in parts[:width]]
        except ValueError:
            if not rows:  # a header line
                continue
            bad.append(lineno)
            diags.append(_diag("LAB-I202", Severity.WARNING, "row with non-numeric fields dropped", file, lineno))
            continue
        rows.append(vals)
        lines.append(lineno)
    if fast is not None:
        rows = fast  # type: ignore[assignment]
    if not len(rows):
        raise _error("LAB-I201", f"{file}: no skeleton rows (expected a timestamp then 25 joints x (x, y, z, state))",
                     file, hint="for other capture systems use --mapping with a generic CSV or .npy")
    a = np.asarray(rows, dtype=float)
    body = a[:, 1:].reshape(len(a), len(KINECT_JOINTS), 4)
    pos = body[:, :, :3].copy()
    st = body[:, :, 3]
    state = np.where(np.isfinite(st), np.clip(np.nan_to_num(st), NOT_TRACKED, TRACKED), NOT_TRACKED).astype(np.int8)
    t, keep = _times_from_raw(a[:, 0], len(a), fps, file, diags)
    cap = Capture(t, pos[keep], KINECT_JOINTS, file, state[keep], False, diags)
    return cap


def load_mapping(mapping: str | Path | Mapping) -> dict:
    """A mapping file (JSON or TOML) or dict:

    ``joints``: laban joint name -> the capture's joint name (CSV column prefix) or index
    (.npy); ``names``: the .npy joint names in order (instead of indices); optional
    ``fps``, ``time_column``, ``time_unit`` (s, ms, us, ticks), ``scale`` (to metres; only
    for jump detection), ``left_handed``."""
    if isinstance(mapping, Mapping):
        return _check_mapping(dict(mapping), "<mapping>")
    p = Path(mapping)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise _error("LAB-I206", f"cannot read mapping file {p}: {e.strerror or e}", str(p)) from None
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except Exception as e:  # json.JSONDecodeError / tomllib.TOMLDecodeError
        raise _error("LAB-I206", f"mapping file {p} is not valid {p.suffix.lstrip('.') or 'JSON'}: {e}", str(p)) from None
    return _check_mapping(data, str(p))


def _check_mapping(data, where: str) -> dict:
    p = where
    if not isinstance(data, dict) or not isinstance(data.get("joints"), dict):
        raise _error("LAB-I206", f"mapping file {p} needs a `joints` table: laban joint -> capture joint", str(p),
                     hint="known laban joints: " + ", ".join(NOTATION_JOINTS))
    unknown = sorted(set(data["joints"]) - set(KINECT_JOINTS))
    if unknown:
        raise _error("LAB-I206", f"mapping file {p}: unknown laban joint(s) {', '.join(unknown)}", str(p),
                     hint="known joints: " + ", ".join(KINECT_JOINTS))
    return data


def read_generic(path: str | Path, mapping: str | Path | Mapping | None, *, fps: float | None = None) -> Capture:
    """Read a generic capture with a mapping (see :func:`load_mapping`).

    CSV: a header row; an optional time column (``time``, ``t``, ``timestamp`` or the
    mapping's ``time_column``); per joint three columns ``NAME_x, NAME_y, NAME_z`` (also
    ``NAME.x`` or ``NAME:x``). NPY: an array (T, J, 3) or (T, 3J); NPZ: arrays
    ``positions`` and optionally ``times`` [s]."""
    p = Path(path)
    file = str(path)
    if mapping is None:
        raise _error("LAB-I206", f"{file}: a generic capture needs a mapping file (--mapping)", file,
                     hint="a JSON/TOML file with `joints = {shoulder_left = \"LShoulder\", ...}`")
    m = load_mapping(mapping)
    jmap: dict = m["joints"]
    fps = fps or m.get("fps")
    diags: list[Diagnostic] = []
    suffix = p.suffix.lower()
    raw_t: np.ndarray | None = None
    if suffix in (".npy", ".npz"):
        try:
            loaded = np.load(p, allow_pickle=False)
        except Exception as e:
            raise _error("LAB-I201", f"cannot read {file} as a numpy array: {e}", file) from None
        if suffix == ".npz":
            if "positions" not in loaded:
                raise _error("LAB-I201", f"{file}: the .npz needs an array `positions`", file)
            arr = np.asarray(loaded["positions"], dtype=float)
            raw_t = np.asarray(loaded["times"], dtype=float) if "times" in loaded else None
            if raw_t is not None and not fps:
                m.setdefault("time_unit", "s")
        else:
            arr = np.asarray(loaded, dtype=float)
        if arr.ndim == 2 and arr.shape[1] % 3 == 0:
            arr = arr.reshape(arr.shape[0], -1, 3)
        if arr.ndim != 3 or arr.shape[2] != 3:
            raise _error("LAB-I201", f"{file}: expected an array of shape (frames, joints, 3), got {arr.shape}", file)
        names = m.get("names")
        cols: dict[str, np.ndarray] = {}
        for lj, cj in jmap.items():
            if isinstance(cj, int):
                idx = cj
            elif names and cj in names:
                idx = list(names).index(cj)
            else:
                raise _error("LAB-I206", f"mapping: joint {lj!r} -> {cj!r} is neither an index nor in `names`", file)
            if not 0 <= idx < arr.shape[1]:
                raise _error("LAB-I206", f"mapping: joint {lj!r} index {idx} out of range (array has {arr.shape[1]} joints)", file)
            cols[lj] = arr[:, idx, :]
        n = arr.shape[0]
    else:
        cols, raw_t, n = _read_generic_csv(p, jmap, m.get("time_column"), diags)
    joints = tuple(cols)
    pos = np.stack([cols[j] for j in joints], axis=1) if joints else np.zeros((n, 0, 3))
    t, keep = _times_from_raw(raw_t, n, fps, file, diags, m.get("time_unit"))
    scale = float(m.get("scale", 1.0))
    return Capture(t, pos[keep] * scale, joints, file, None, bool(m.get("left_handed", False)), diags)


def _read_generic_csv(p: Path, jmap: Mapping, time_col: str | None, diags: list[Diagnostic]):
    file = str(p)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise _error("LAB-I201", f"cannot read capture {file}: {e.strerror or e}", file) from None
    all_lines = text.splitlines()
    if not all_lines:
        raise _error("LAB-I201", f"{file} is empty", file)
    header = [h.strip().strip('"') for h in all_lines[0].split(",")]
    index = {h: i for i, h in enumerate(header)}
    tcol = None
    for cand in ([time_col] if time_col else ["time", "t", "timestamp", "Time", "Timestamp"]):
        if cand in index:
            tcol = index[cand]
            break
    if time_col and tcol is None:
        raise _error("LAB-I206", f"{file}: no time column {time_col!r} in the header", file)
    colidx: dict[str, tuple[int, int, int]] = {}
    for lj, cj in jmap.items():
        found = None
        for sep in ("_", ".", ":", " "):
            keys = [f"{cj}{sep}{a}" for a in "xyz"]
            if all(k in index for k in keys):
                found = tuple(index[k] for k in keys)
                break
            keys = [f"{cj}{sep}{a}" for a in "XYZ"]
            if all(k in index for k in keys):
                found = tuple(index[k] for k in keys)
                break
        if found is None:
            raise _error("LAB-I206", f"{file}: no columns {cj}_x, {cj}_y, {cj}_z for laban joint {lj!r}", file,
                         hint="header has: " + ", ".join(header[:12]) + (" ..." if len(header) > 12 else ""))
        colidx[lj] = found  # type: ignore[assignment]
    need = max(max(v) for v in colidx.values()) + 1 if colidx else 0
    if tcol is not None:
        need = max(need, tcol + 1)
    data: list[list[float]] = []
    times: list[float] = []
    for lineno, line in enumerate(all_lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split(",")
        if len(parts) < need:
            diags.append(_diag("LAB-I202", Severity.WARNING, f"truncated row with {len(parts)} fields dropped", file, lineno))
            continue
        try:
            row = [float(parts[i]) if parts[i].strip() else math.nan for v in colidx.values() for i in v]
            tt = float(parts[tcol]) if tcol is not None else math.nan
        except ValueError:
            diags.append(_diag("LAB-I202", Severity.WARNING, "row with non-numeric fields dropped", file, lineno))
            continue
        data.append(row)
        times.append(tt)
    if not data:
        raise _error("LAB-I201", f"{file}: no data rows", file)
    a = np.asarray(data, dtype=float).reshape(len(data), len(colidx), 3)
    cols = {lj: a[:, k, :] for k, lj in enumerate(colidx)}
    raw_t = np.asarray(times) if tcol is not None else None
    return cols, raw_t, len(data)
