"""Joint names, NAOqi chain names and limits of the simulated robot.

NAOqi addresses joints by name, by chain ("Head", "LArm", "RArm", "LLeg", "RLeg", "Leg"
on Pepper) or by the whole body ("Body", "Joints", "JointActuators"). The chains are
derived from the robot's joint names the way Aldebaran names them, so the same code
serves Pepper and NAO (and any robot whose joints follow the convention)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["NaoqiError", "JointCatalog", "BODY_NAMES"]

BODY_NAMES = ("Body", "Joints", "JointActuators", "Actuators")

_ARM_PARTS = ("Shoulder", "Elbow", "Wrist", "Hand")
_LEG_PARTS = ("Hip", "Knee", "Ankle")


class NaoqiError(RuntimeError):
    """An error a NAOqi module raises to its caller: ``Module::method`` then the reason,
    the form ALMotion uses (``ALMotion::angleInterpolation\\n\\tUnknown joint ...``)."""

    def __init__(self, module: str, method: str, reason: str) -> None:
        super().__init__(f"{module}::{method}\n\t{reason}")
        self.module, self.method, self.reason = module, method, reason


def _chain_of(joint: str) -> str | None:
    if joint.startswith("Head"):
        return "Head"
    side = joint[0] if joint[:1] in ("L", "R") and joint[1:2].isupper() else ""
    rest = joint[1:] if side else joint
    if any(rest.startswith(p) for p in _ARM_PARTS):
        return f"{side}Arm" if side else None
    if any(rest.startswith(p) for p in _LEG_PARTS):
        return f"{side}Leg" if side else "Leg"
    return None


@dataclass(frozen=True)
class JointCatalog:
    """The joints NAOqi exposes, in body order, with their limits [rad, rad/s]."""

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]

    @classmethod
    def for_robot(cls, robot, joints: tuple[str, ...]) -> "JointCatalog":
        lim = robot.limits
        return cls(tuple(joints), tuple(lim[j].lower for j in joints), tuple(lim[j].upper for j in joints),
                   tuple(lim[j].velocity for j in joints))

    def index(self, name: str) -> int:
        return self.names.index(name)

    def chains(self) -> dict[str, tuple[str, ...]]:
        out: dict[str, list[str]] = {}
        for j in self.names:
            c = _chain_of(j)
            if c:
                out.setdefault(c, []).append(j)
        return {k: tuple(v) for k, v in out.items()}

    def expand(self, module: str, method: str, names) -> list[str]:
        """``names`` (a joint, a chain, "Body", or a list of those) -> joint names, in the
        order given; NaoqiError naming the first unknown name."""
        items = [names] if isinstance(names, str) else list(names) if isinstance(names, (list, tuple)) else None
        if not items:
            raise NaoqiError(module, method, f"names must be a joint or chain name or a non-empty list of them, got {names!r}")
        chains = self.chains()
        out: list[str] = []
        for n in items:
            if not isinstance(n, str):
                raise NaoqiError(module, method, f"names must be strings, got {n!r}")
            if n in BODY_NAMES:
                out.extend(self.names)
            elif n in chains:
                out.extend(chains[n])
            elif n in self.names:
                out.append(n)
            else:
                known = ", ".join(sorted(chains)) + ", Body"
                raise NaoqiError(module, method, f"Unknown joint or chain name '{n}' (chains: {known}; joints: "
                                 f"{', '.join(self.names)})")
        return out

    def clip(self, joint: str, angle: float) -> float:
        """NAOqi clips commanded angles to the joint's range."""
        i = self.index(joint)
        return min(max(float(angle), self.lower[i]), self.upper[i])
