"""The layer rules of DESIGN.md, checked on every module, and no import circle between files.

perception, planning and calibration are pure computation; drivers are hardware I/O
only; sim_fakes never reach into the controller; core and config stay at the bottom.
Imports inside functions count too: a lazy import still ties the layers together.
A device package's lazy export (``from drivers.ur5 import UR5RTDEArm``) is followed to
the inner module that defines the name, so a circle cannot hide behind a package.
"""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core", "config", "controller", "drivers", "perception", "planning", "calibration", "sim_fakes", "bench")
FORBIDDEN = {
    "perception": {"drivers", "controller", "sim_fakes"},
    "planning": {"drivers", "controller", "sim_fakes"},
    "calibration": {"drivers", "controller", "sim_fakes"},
    "drivers": {"controller", "perception", "sim_fakes"},
    "sim_fakes": {"controller"},
    "config": {"controller", "drivers", "perception", "planning", "calibration", "sim_fakes"},
    "core": set(LAYERS) - {"core"},
}


def _modules() -> dict[str, Path]:
    mods = {}
    for layer in LAYERS:
        for path in sorted((ROOT / layer).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return mods


MODULES = _modules()


def _lazy_exports(path: Path) -> dict[str, str]:
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "_EXPORTS" for t in node.targets):
            return ast.literal_eval(node.value)
    return {}


EXPORTS = {m: _lazy_exports(p) for m, p in MODULES.items() if p.name == "__init__.py"}


def _imports(module: str, path: Path):
    """(line, imported first-party module) for every import in the file, lazy exports followed."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                if full in MODULES:
                    yield node.lineno, full
                elif alias.name in EXPORTS.get(base, {}):
                    yield node.lineno, f"{base}.{EXPORTS[base][alias.name]}"
                else:
                    yield node.lineno, base


def _first_party(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _violations(modules: dict[str, Path]) -> list[str]:
    broken = []
    for module, path in modules.items():
        forbidden = FORBIDDEN.get(module.split(".")[0], set())
        for line, imported in _imports(module, path):
            if imported.split(".")[0] in forbidden:
                broken.append(f"{module} (line {line}) imports {imported}")
    return broken


def test_layers_import_only_what_design_allows():
    broken = _violations(MODULES)
    assert not broken, "layer rule broken (DESIGN.md):\n" + "\n".join(broken)


def test_no_import_circle_between_files():
    edges = {m: set() for m in MODULES}
    for module, path in MODULES.items():
        for _, imported in _imports(module, path):
            target = _first_party(imported)
            # a package's own __init__ and its children are one unit, not a circle
            if target and target != module and not target.startswith(module + ".") \
                    and not module.startswith(target + "."):
                edges[module].add(target)
    state, stack = {}, []

    def circle_from(u):
        state[u] = "open"
        stack.append(u)
        for v in sorted(edges[u]):
            if state.get(v) == "open":
                return stack[stack.index(v):] + [v]
            if v not in state and (found := circle_from(v)):
                return found
        state[u] = "done"
        stack.pop()
        return None

    for module in sorted(MODULES):
        if module not in state and (found := circle_from(module)):
            pytest.fail("import circle: " + " -> ".join(found))


@pytest.mark.parametrize("package", sorted(p for p, e in EXPORTS.items() if e))
def test_every_export_resolves(package):
    mod = importlib.import_module(package)
    missing = [name for name in mod.__all__ if not hasattr(mod, name)]
    assert not missing, f"{package} exports names its modules do not define: {missing}"


def test_the_rule_check_names_a_forbidden_import(tmp_path):
    """The check is live: a perception module importing a driver is reported, export followed."""
    probe = tmp_path / "probe.py"
    probe.write_text("import numpy\n\n\ndef f():\n    from drivers.ur5 import UR5RTDEArm\n")
    assert _violations({"perception.probe": probe}) == ["perception.probe (line 5) imports drivers.ur5.rtde"]
