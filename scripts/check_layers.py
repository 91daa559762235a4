"""The import-layering check: which of our modules may import which (docs/design.md, "Layers").

    python scripts/check_layers.py [ROOT]        # exit 0: every import follows the rules; 1: not

Every ``import`` and ``from ... import`` in the packages below (function-level ones too: a lazy
import is still a dependency) is mapped to the layers of the importing and the imported
module; an import that its layer does not allow is one line ``file:line: A imports B (...)``.
A module of ours that belongs to no layer is an error too, so a new module is placed on
purpose. Exceptions are listed with the reason; one that no longer occurs is an error, so the
list only shrinks.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

PACKAGES = ("mamp_base", "statespaces", "primitives", "ompl_mamp")

#: Layer -> the module prefixes in it (a prefix holds the module and its submodules).
LAYERS: dict[str, tuple[str, ...]] = {
    "base": ("mamp_base",),
    # the vehicle-model interface (statespaces.model) at the bottom of the models; the vehicles on it
    # (the 2-trailer, and statespaces.vehicles: the registry and one module per further model, so a
    # new model needs no rule); the rest of statespaces (geometry, OMPL) on both
    "interface": ("statespaces.model",),
    "vehicles": ("statespaces.tractor_trailer", "statespaces.vehicles"),
    "models": ("statespaces",),
    "primitives": ("primitives",),
    # the data model and plumbing every layer above may use
    "neutral": (
        "ompl_mamp.errors",
        "ompl_mamp.files",
        "ompl_mamp.inputs",
        "ompl_mamp.budget",
        "ompl_mamp.obstacles",
        "ompl_mamp.scenario",
        "ompl_mamp.solution",
        "ompl_mamp.metrics",
    ),
    "validate": ("ompl_mamp.validate",),
    "improve": ("ompl_mamp.improve",),
    "collision": ("ompl_mamp.collision",),
    "single": ("ompl_mamp.single",),
    "multi": ("ompl_mamp.multi", "ompl_mamp.ompl_planner"),
    # connect: exact user poses, composed of the lattice, step-2 maneuvers and the validator;
    # escape: the multi-point turns connect warm-starts those maneuvers with
    "api": ("ompl_mamp.api", "ompl_mamp.connect", "ompl_mamp.escape", "ompl_mamp.precompile"),
    # user-facing libraries (pictures, exchange formats, benchmarks, the HTML viewer)
    "libraries": ("ompl_mamp.viz", "ompl_mamp.formats", "ompl_mamp.bench", "ompl_mamp.viewer"),
    "commands": ("ompl_mamp.commands", "ompl_mamp.cli"),
    "package": ("ompl_mamp.__init__",),  # ompl_mamp itself: the public names (plan, Scenario, ...)
}

_BELOW_API = {
    "base",
    "interface",
    "vehicles",
    "models",
    "primitives",
    "neutral",
    "validate",
    "improve",
    "collision",
    "single",
    "multi",
}
#: what "the models" means to the layers above: the interface, the vehicles and the rest of statespaces
_MODELS = {"interface", "vehicles", "models"}

#: Layer -> the other layers it may import (its own is always allowed).
ALLOWED: dict[str, set[str]] = {
    "base": set(),
    "interface": {"base"},
    "vehicles": {"base", "interface"},
    "models": {"base"} | _MODELS,
    "primitives": {"base"} | _MODELS,
    "neutral": {"base"} | _MODELS,
    "validate": {"base", "neutral"} | _MODELS,
    "improve": {"base", "neutral"} | _MODELS,
    "collision": {"base", "primitives", "neutral"} | _MODELS,
    "single": {"base", "primitives", "neutral", "collision"} | _MODELS,
    "multi": {"base", "primitives", "neutral", "collision", "single"} | _MODELS,
    "api": _BELOW_API,
    "libraries": _BELOW_API | {"api", "package"},
    "commands": {"base", "neutral", "api", "libraries", "package"},
    "package": {"neutral", "api"},
}

#: (importing module, imported module) -> why it is allowed for now.
EXCEPTIONS: dict[tuple[str, str], str] = {
    (
        "ompl_mamp.collision.discs",
        "ompl_mamp.single.base",
    ): "annotations only (Move, LatticeState): they belong with the lattice in primitives/, a move "
    "that edits ompl_mamp/single/base.py, which the step-1 rewrite is changing",
    (
        "ompl_mamp.improve.driver",
        "ompl_mamp.validate",
    ): "step 2 accepts a candidate only when the exact validator passes it (inside its anytime loop)",
    (
        "ompl_mamp.scenario",
        "ompl_mamp.validate",
    ): "geometry_findings checks starts and goals with the exact validator's World "
    "(validate imports only the models: no cycle)",
}


@dataclass(frozen=True)
class Violation:
    file: Path
    line: int
    importer: str
    imported: str
    why: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.importer} imports {self.imported} ({self.why})"


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1 and parts[:-1] != ["ompl_mamp"]:
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> str | None:
    """The layer of a module: the one with the longest matching prefix."""
    best, best_len = None, -1
    for layer, prefixes in LAYERS.items():
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = layer, len(prefix)
    return best


def _is_module(root: Path, dotted: str) -> bool:
    p = root.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _canonical(module: str) -> str:
    return "ompl_mamp.__init__" if module == "ompl_mamp" else module


def imports_of(root: Path, path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import of our packages in one file, relative ones resolved;
    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module."""
    module = module_name(root, path)
    package = module.rsplit(".", 1)[0] if path.name != "__init__.py" else module.removesuffix(".__init__")
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] in PACKAGES]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] not in PACKAGES:
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((node.lineno, sub if _is_module(root, sub) else target))
    return sorted({(line, _canonical(m)) for line, m in out})


def check(root: Path) -> tuple[list[Violation], int, int]:
    """(violations, modules checked, imports checked) of the tree at ``root``."""
    root = root.resolve()
    violations: list[Violation] = []
    used: set[tuple[str, str]] = set()
    n_modules = n_imports = 0
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            importer = _canonical(module_name(root, path))
            rel = path.relative_to(root)
            n_modules += 1
            here = layer_of(importer)
            if here is None:
                violations.append(Violation(rel, 1, importer, "-", "the module is in no layer: add it to LAYERS"))
                continue
            for line, imported in imports_of(root, path):
                n_imports += 1
                there = layer_of(imported)
                if there is None or there == here or there in ALLOWED[here]:
                    continue  # a module in no layer is reported where it is defined
                key = (importer.removesuffix(".__init__"), imported.removesuffix(".__init__"))
                if key in EXCEPTIONS:
                    used.add(key)
                    continue
                may = ", ".join(sorted(ALLOWED[here])) or "nothing of ours"
                violations.append(
                    Violation(
                        rel, line, importer, imported, f"layer {here} may not import layer {there}; it may import {may}"
                    )
                )
    for key in sorted(set(EXCEPTIONS) - used):
        violations.append(
            Violation(
                Path(__file__).name, 1, key[0], key[1], "an exception that no longer occurs: remove it from EXCEPTIONS"
            )
        )
    return violations, n_modules, n_imports


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    root = Path(args[0]) if args else Path(__file__).resolve().parent.parent
    violations, n_modules, n_imports = check(root)
    for v in violations:
        print(v)
    if violations:
        print(f"layers: {len(violations)} broken rule(s) in {n_modules} modules", file=sys.stderr)
        return 1
    print(
        f"layers: {n_modules} modules, {n_imports} imports of ours, every one within the rules "
        f"({len(EXCEPTIONS)} listed exceptions)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
