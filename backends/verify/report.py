"""The result of verifying one gesture on one robot, and its JSON form (issue 5)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from laban.lang.errors import Diagnostic, Severity

__all__ = ["VerifyReport", "Finding", "summary_table", "failure_counts", "ROBOT_PROPERTY", "LABAN"]

ROBOT_PROPERTY = "robot property"  # VerifyReport.failure_kind: the robot cannot (body, effort, reach)
LABAN = "laban"  # ... laban could and did not (path, tracking, limits, legibility, compile): a bug to fix


@dataclass(frozen=True)
class Finding:
    """One failed check at one time: ``kind`` is ``tracking``, ``position``, ``velocity``,
    ``force``, ``collision`` or ``legibility``."""

    kind: str
    time: float
    message: str
    joint: str | None = None
    links: tuple[str, str] | None = None
    value: float | None = None
    limit: float | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "time": round(self.time, 4), "message": self.message}
        if self.joint is not None:
            out["joint"] = self.joint
        if self.links is not None:
            out["links"] = list(self.links)
        if self.value is not None:
            out["value"] = round(self.value, 6)
        if self.limit is not None:
            out["limit"] = round(self.limit, 6)
        return out


@dataclass
class VerifyReport:
    """Everything ``laban verify`` measured for one gesture on one robot.

    ``tracking``: ``rms_deg`` is the worst joint's RMS error [deg] over the run,
    ``max_deg`` the largest error of any joint at any step, ``per_joint`` the RMS and max of
    each driven joint. ``legibility``: ``match_rate`` over the symbols the robot can
    reach (``reachable``), ``distance_rad`` the score distance D, ``per_symbol`` detail.
    ``sim``: duration [s], wall time [s] and real-time factor of the MuJoCo run."""

    robot: str
    gesture: str
    tracking: dict[str, Any]
    limit_violations: list[Finding]
    collisions: list[Finding]
    legibility: dict[str, Any]
    diagnostics: list[Diagnostic]
    sim: dict[str, Any] = field(default_factory=dict)
    file: str | None = None
    reasons: list[Any] = field(default_factory=list)  # reasons.Reason, one per error

    @property
    def passed(self) -> bool:
        return not any(d.severity is Severity.ERROR for d in self.diagnostics)

    @property
    def failure_kind(self) -> str | None:
        """None when passed; ``"robot property"`` when every error's reason is a property
        of the robot (body, effort, reach); else ``"laban"`` (a limit of laban to fix)."""
        if self.passed:
            return None
        if self.reasons and all(r.robot_property for r in self.reasons):
            return ROBOT_PROPERTY
        return LABAN

    @property
    def primary_reason(self) -> Any:
        """The reason the report is counted under: its first reason of its failure kind
        (a laban limitation is never hidden behind an earlier robot property)."""
        kind = self.failure_kind
        for r in self.reasons:
            if r.robot_property == (kind == ROBOT_PROPERTY):
                return r
        return None

    def worst(self) -> str:
        """One line for the summary table: the error of the primary reason, starting with
        the reason's category (or the first error / warning)."""
        r = self.primary_reason
        if r is not None:
            for d in self.diagnostics:
                if d.severity is Severity.ERROR and d.code == r.code and d.extra.get("reason") == r.category:
                    return f"{r.category}: {d.code} {r.message}"
        for sev in (Severity.ERROR, Severity.WARNING):
            for d in self.diagnostics:
                if d.severity is sev:
                    return f"{d.code} {d.message}"
        return ""

    def to_json(self, detail: bool = False) -> dict[str, Any]:
        leg = {"match_rate": self.legibility.get("match_rate"), "distance_rad": self.legibility.get("distance_rad")}
        trk = {"rms_deg": self.tracking.get("rms_deg"), "max_deg": self.tracking.get("max_deg")}
        if detail:
            leg.update({k: v for k, v in self.legibility.items() if k not in leg})
            trk.update({k: v for k, v in self.tracking.items() if k not in trk})
        out = {
            "robot": self.robot,
            "gesture": self.gesture,
            "passed": self.passed,
            "tracking": trk,
            "limit_violations": [f.to_json() for f in self.limit_violations],
            "collisions": [f.to_json() for f in self.collisions],
            "legibility": leg,
            "diagnostics": [d.to_json() for d in self.diagnostics],
            "reasons": [r.to_json() for r in self.reasons],
            "failure_kind": self.failure_kind,
        }
        if detail:
            out["sim"] = self.sim
        return out


def blocked_symbols(report: VerifyReport) -> int:
    """Symbols the compiler performed off their direction because the body or an
    actuator's effort is in the way (fidelity status ``blocked``): not counted in the
    match rate, so the table shows them."""
    return sum(1 for e in report.legibility.get("per_symbol", ()) if e.get("status") == "blocked")


def summary_table(reports: list[VerifyReport], width: int = 100) -> str:
    """gesture x robot: pass/fail, tracking, match rate, blocked symbols and the worst finding."""
    rows = [("gesture", "robot", "result", "rms", "match", "blocked", "worst finding")]
    for r in reports:
        mr = r.legibility.get("match_rate")
        rms = r.tracking.get("rms_deg")  # None when the gesture did not compile for the robot
        nb = blocked_symbols(r)
        rows.append((r.gesture, r.robot, "pass" if r.passed else "FAIL", "-" if rms is None else f"{rms:.2f}",
                     "-" if mr is None else f"{mr:.2f}", str(nb) if nb else "-", r.worst()))
    n_cols = len(rows[0]) - 1
    w = [max(len(row[i]) for row in rows) for i in range(n_cols)]
    lines = []
    for row in rows:
        head = "  ".join(c.ljust(w[i]) for i, c in enumerate(row[:n_cols]))
        tail = row[n_cols]
        room = max(20, width - len(head) - 2)
        if len(tail) > room:
            tail = tail[: room - 3] + "..."
        lines.append(f"{head}  {tail}".rstrip())
    n_fail = sum(1 for r in reports if not r.passed)
    n_blocked = sum(blocked_symbols(r) for r in reports)
    blocked = (f"; {n_blocked} symbols blocked by the body or an actuator's effort (performed off their "
               f"direction, ROB-W008)") if n_blocked else ""
    lines.append(f"{len(reports)} runs: {len(reports) - n_fail} passed, {n_fail} failed{failure_counts(reports)}"
                 f"{blocked}")
    return "\n".join(lines)


def failure_counts(reports: list[VerifyReport]) -> str:
    """`` (96 robot property: body 70, effort 26; 9 laban: path 9)``: failed reports by
    failure kind and primary reason; empty when none failed."""
    groups: dict[str, dict[str, int]] = {ROBOT_PROPERTY: {}, LABAN: {}}
    for r in reports:
        kind = r.failure_kind
        if kind is None:
            continue
        p = r.primary_reason
        cat = p.category if p is not None else "unclassified"
        groups[kind][cat] = groups[kind].get(cat, 0) + 1
    parts = []
    for kind, cats in groups.items():
        if cats:
            detail = ", ".join(f"{c} {n}" for c, n in sorted(cats.items(), key=lambda kv: (-kv[1], kv[0])))
            parts.append(f"{sum(cats.values())} {kind}: {detail}")
    return f" ({'; '.join(parts)})" if parts else ""
