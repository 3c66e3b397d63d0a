"""Only the cell assembly builds arms: a walk over the code for constructions of arm drivers
(every ``Arm`` subclass under drivers/) and of ``SafeArm`` anywhere else."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ASSEMBLY = Path("controller/assembly/arms.py")
SKIP = {"tests", ".venv", ".git", "__pycache__"}
# The simulated world owns its simulated arms (it moves them through its own scene); everything
# that commands them gets them from the assembly.
SIM_OWNERS = {Path("sim_fakes/world/cell.py"), Path("sim_fakes/panda/sim_backend.py")}


def _sources():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if not SKIP.intersection(rel.parts):
            yield rel, ast.parse(path.read_text(), str(rel))


def _arm_classes() -> set[str]:
    """Classes deriving (directly or not) from drivers.interfaces.Arm, by name."""
    bases: dict[str, set[str]] = {}
    for _, tree in _sources():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                bases[node.name] = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases}
    arms, grew = {"Arm"}, True
    while grew:
        new = {name for name, b in bases.items() if b & arms} - arms
        arms |= new
        grew = bool(new)
    return arms - {"Arm"}


def _constructions(names: set[str]):
    for rel, tree in _sources():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                if name in names:
                    yield rel, node.lineno, name


def test_arm_drivers_are_built_only_by_the_assembly():
    arms = _arm_classes()
    assert {"UR5RTDEArm", "PandaZenoh", "SafeArm", "SimArm"} <= arms
    offenders = [f"{rel}:{line} builds {name}" for rel, line, name in _constructions(arms)
                 if rel != ASSEMBLY and not (name == "SimArm" and rel in SIM_OWNERS)]
    assert offenders == [], "raw arm drivers built outside controller/assembly/arms.py:\n" + "\n".join(offenders)


def test_the_assembly_wraps_every_arm_it_builds():
    tree = ast.parse((ROOT / ASSEMBLY).read_text())
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        returns = [r.value for r in ast.walk(fn) if isinstance(r, ast.Return)]
        assert returns, fn.name
        for r in returns:
            calls = r.elts if isinstance(r, ast.Tuple) else [r]
            assert all(isinstance(c, ast.Call) and getattr(c.func, "id", "") == "SafeArm" for c in calls), fn.name
