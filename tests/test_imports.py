"""The structure drawn from the imports: no circle between app's modules, and no arrow from a lower
layer up to the window, its ImGui panels or the entry modules (README, "How it is put together")."""

from __future__ import annotations

import ast
import re
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"
#: The layers on top, each importing only what is below it (or itself): entry > window > ui.
TOP = ("app.entry", "app.window", "app.ui")


def module_name(path: Path) -> str:
    """app/host/child.py -> app.host.child; a package's __init__ is the package."""
    parts = path.relative_to(APP.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """The app modules a file imports, at its top or inside functions (not those only for type
    checking, which are never imported at run time)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and "TYPE_CHECKING" in ast.unparse(node.test) for n in ast.walk(node)}
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)  # `from app import x`
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name == "app" or name.startswith("app.")}


def graph() -> dict[str, set[str]]:
    """Every app module and the app modules it imports (`from app.x import y`: app.x, and app.x.y
    when that is a module)."""
    names = {module_name(path): path for path in sorted(APP.rglob("*.py"))}
    return {name: imports(path) & set(names) for name, path in names.items()}


def layer(module: str) -> int:
    """0 for the library, then ui, window and entry (a `__main__` is an entry module)."""
    if module.endswith("__main__"):
        return len(TOP)
    for i, top in enumerate(TOP):
        if module == top or module.startswith(top + "."):
            return len(TOP) - i
    return 0


def test_no_import_circle() -> None:
    """No module reaches itself by following imports (depth-first search for a back edge)."""
    edges = graph()
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for target in sorted(edges.get(module, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[module] = 2
        return None

    for module in sorted(edges):
        if module not in state and (cycle := visit(module)):
            raise AssertionError(f"import circle: {' -> '.join(cycle)}")


def test_no_arrow_up_to_the_window_ui_or_entry_modules() -> None:
    """A module imports nothing of a layer above its own (the library nothing of ui/, window/ or
    entry/; ui/ nothing of window/ or entry/; window/ nothing of entry/)."""
    edges = graph()
    upward = sorted(f"{m} -> {t}" for m, targets in edges.items() for t in targets if layer(t) > layer(m))
    assert upward == []


def test_the_check_sees_real_arrows() -> None:
    """The graph is read from the files: the window imports the host, the CLI the study commands."""
    edges = graph()
    assert "app.host.start" in edges["app.window.app"]
    assert "app.entry.study_commands" in edges["app.entry.cli"]
    assert layer("app.window.app") > layer("app.ui.overlay") > layer("app.host.protocol")


#: pybullet's calls on bodies (poses, velocities, collisions, dynamics, constraints, contacts, rays).
BODY_CALL = re.compile(r"\.(getBase\w+|resetBase\w+|setCollisionFilter\w+|changeDynamics|getClosestPoints|"
                       r"getContactPoints|rayTest\w*|applyExternal\w+|createConstraint|changeConstraint|"
                       r"removeBody|removeConstraint|getNumJoints|getJointState\w*|resetJointState\w*|"
                       r"setJointMotorControl\w*|getLinkState\w*|loadURDF|createMultiBody)\(")


def test_only_the_world_calls_pybullet_on_its_bodies() -> None:
    """`World` is the only writer (and reader) of its bodies: nothing outside app/world/ and the
    physics client calls pybullet on a body (the runtime only steps the client)."""
    calls = []
    for path in sorted(APP.rglob("*.py")):
        name = module_name(path)
        if name.startswith("app.world") or name == "app.physics":
            continue
        calls += [f"{name}:{n}" for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
                  if BODY_CALL.search(line)]
    assert calls == []
    assert BODY_CALL.search("world.physics.resetBaseVelocity(body, v, w)")  # the pattern finds a call
