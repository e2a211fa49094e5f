"""The imports obey the layers: lang <- compiler <- (library | backends) <- verify <-
runtime, and the tools (CLI commands, lint, importers, notation) on top.

Every ``import`` / ``from ... import`` of every module of the package is read from its
source (module level and inside functions alike: a lazy import is still a dependency) and
checked against the layer of the importing module: a module may import its own layer
and the layers below, never one above."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# (layer, rank, module prefixes) from the bottom up; the longest matching prefix decides.
# A module may import its own layer and layers of a lower rank; two layers of the same
# rank are independent (the gesture library and the robot backends know nothing of each
# other). The gesture library (stdlib_gestures: .lab files, the engine that picks a
# gesture for a text) is built on the compiler alone; the runtime (the service, the
# drivers) performs library gestures and plays through the verifier's simulation.
LAYERS: tuple[tuple[str, int, tuple[str, ...]], ...] = (
    # below everything: where the caches live (it imports nothing of laban)
    ("support", -1, ("laban.cachedir",)),
    ("lang", 0, ("laban.lang",)),
    ("compiler", 1, ("laban.compiler",)),
    ("library", 2, ("laban.stdlib_gestures",)),
    ("backends", 2, ("laban.backends",)),
    ("verify", 3, ("laban.backends.verify",)),
    ("runtime", 4, ("laban.backends.runtime",)),
    # on top: the tools built on all of it, and what wires it up (CLI, the package root)
    # (the HTTP service with its authoring studio, the simulated NAOqi robot, the language server)
    ("tools", 5, ("laban", "laban.cli", "laban.lang.notation", "laban.lang.interop", "laban.lang.lint",
                  "laban.lang.commands", "laban.backends.commands", "laban.backends.verify.commands",
                  "laban.backends.runtime.commands", "laban.stdlib_gestures.commands", "laban.stdlib_gestures.rebuild",
                  "laban.backends.runtime.server", "laban.backends.runtime.service", "laban.backends.runtime.front",
                  "laban.backends.runtime.authoring", "laban.backends.runtime.studio",
                  "laban.backends.naoqi_sim", "laban.lsp")),
)
RANK = {name: rank for name, rank, _ in LAYERS}


def layer_of(module: str) -> tuple[str, str]:
    """(layer name, the prefix that put the module there)."""
    best = ("tools", "laban")
    for name, _rank, prefixes in LAYERS:
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) >= len(best[1]):
                best = (name, p)
    return best


def module_name(path: Path) -> str:
    parts = ["laban", *path.relative_to(ROOT).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def package_modules() -> list[Path]:
    # .venv (CI makes it inside the checkout), .git, build/: not the package
    return [p for p in sorted(ROOT.rglob("*.py"))
            if not ({"tests", "benchmarks", "docs", "build"} & set(p.relative_to(ROOT).parts))
            and not any(x.startswith(".") for x in p.relative_to(ROOT).parts[:-1])]


@functools.lru_cache(maxsize=None)
def imports_of(path: Path) -> list[tuple[str, int]]:
    """Every laban module ``path`` imports (absolute names), with the line."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names = [".".join(base + ([node.module] if node.module else []))]
            elif node.module == "laban" and [a.name for a in node.names] == ["__version__"]:
                continue  # the version is everyone's
            else:
                names = [node.module or ""]
        else:
            continue
        out += [(n, node.lineno) for n in names if n == "laban" or n.startswith("laban.")]
    return out


def allowed(layer: str, target: str) -> bool:
    return layer == target or RANK[target] < RANK[layer]


def violations() -> list[str]:
    out = []
    for path in package_modules():
        mod = module_name(path)
        layer, prefix = layer_of(mod)
        for target, line in imports_of(path):
            t_layer, t_prefix = layer_of(target)
            if not allowed(layer, t_layer):
                out.append(f"{path.relative_to(ROOT)}:{line}: {mod} ({layer}) imports {target} ({t_layer})")
    return out


def test_no_import_goes_up_a_layer():
    bad = violations()
    assert bad == [], "\n".join(bad)


def test_the_walk_sees_the_package():
    """Not vacuous: the walk finds the modules of every layer and their imports."""
    mods = [module_name(p) for p in package_modules()]
    seen = {layer_of(m)[0] for m in mods}
    assert seen == set(RANK), seen
    n_imports = sum(len(imports_of(p)) for p in package_modules())
    assert len(mods) > 80 and n_imports > 300, (len(mods), n_imports)


@pytest.mark.parametrize("source,target", [
    ("laban.lang.parser", "laban.compiler.ir"),
    ("laban.compiler.pipeline", "laban.stdlib_gestures"),
    ("laban.backends.paths", "laban.backends.verify.checks"),
    ("laban.backends.compile", "laban.stdlib_gestures"),
    ("laban.stdlib_gestures.engine", "laban.backends.robots"),
    ("laban.backends.verify.checks", "laban.backends.runtime.server"),
    ("laban.backends.runtime.edge", "laban.cli"),
    ("laban.backends.runtime.drivers", "laban.backends.runtime.server"),
])
def test_an_upward_import_is_caught(source, target):
    """The check itself can fail: each of these imports (all were in the code once) is refused."""
    assert not allowed(layer_of(source)[0], layer_of(target)[0])


def test_relative_imports_resolve():
    p = ROOT / "backends" / "verify" / "checks.py"
    names = {n for n, _ in imports_of(p)}
    assert "laban.backends.contact" in names and "laban.compiler.ir" in names
