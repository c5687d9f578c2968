"""The package's rooms import only what the layout allows (README, "Layout")."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The project's top-level packages; scaleout (the job runner) is the base that all may import.
PACKAGES = ("glovebox_env", "agents", "intent", "scaleout")
#: The modules everything in glovebox_env may use.
BASE = {"glovebox_env.errors", "glovebox_env.validation", "glovebox_env.clocks"}
#: Room -> the project's rooms it may import (beyond itself and BASE).
ALLOWED = {
    "glovebox_env.sim": set(),
    "glovebox_env.haptics": {"glovebox_env.sim"},
    "glovebox_env.radiation": {"glovebox_env.sim"},
    "glovebox_env.tasks": {"glovebox_env.sim", "glovebox_env.haptics", "glovebox_env.radiation"},
    "glovebox_env.operators": {
        "glovebox_env.sim",
        "glovebox_env.haptics",
        "glovebox_env.tasks",
        "glovebox_env.action_layout",
    },
    "glovebox_env.devices": {
        "glovebox_env.sim",
        "glovebox_env.action_layout",
        "glovebox_env.datasets",
        "glovebox_env.operators",
        "glovebox_env.episode",
    },
    "intent": set(),
}
#: Rooms of agents, lowest first: each may import those before it, never those after.
AGENT_ROOMS = ("agents.autocomplete", "agents.episode", "agents.learned", "agents.study", "agents.teleop", "agents.cli")


def module_name(path: Path) -> str:
    return ".".join(path.with_suffix("").relative_to(ROOT).parts).removesuffix(".__init__")


def room(module: str) -> str:
    parts = module.split(".")
    if parts[0] in ("intent", "scaleout"):
        return parts[0]
    return ".".join(parts[:2]) if len(parts) > 1 else parts[0]


def runtime_imports(path: Path) -> set[str]:
    """The project modules ``path`` imports, leaving out ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text())
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            skipped.update(id(child) for child in ast.walk(node))
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name.split(".")[0] in PACKAGES}


def project_modules() -> dict[str, Path]:
    return {module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")}


def violations() -> list[str]:
    modules = project_modules()
    found = []
    for name, path in sorted(modules.items()):
        own = room(name)
        for imported in sorted(runtime_imports(path)):
            if imported not in modules and imported.rsplit(".", 1)[0] in modules:
                imported = imported.rsplit(".", 1)[0]  # `from package import name`: the name is not a module
            target = room(imported)
            if target == own or imported in PACKAGES:
                continue
            top, target_top = name.split(".")[0], imported.split(".")[0]
            if top == "scaleout" and target_top != "scaleout":
                found.append(f"{name} imports {imported}: scaleout imports nothing of the project")
            elif target_top == "scaleout":
                continue  # the job runner, under every room
            elif top == "glovebox_env" and target_top != "glovebox_env":
                found.append(f"{name} imports {imported}: glovebox_env imports neither agents nor intent")
            elif top == "intent" and target_top != "intent":
                found.append(f"{name} imports {imported}: intent imports nothing of the project")
            elif own in ALLOWED and imported not in BASE and target not in ALLOWED[own]:
                found.append(f"{name} imports {imported}: {own} may import {sorted(ALLOWED[own] | BASE)}")
            elif own in AGENT_ROOMS and target in AGENT_ROOMS and AGENT_ROOMS.index(target) > AGENT_ROOMS.index(own):
                found.append(f"{name} imports {imported}: {own} sits below {target}")
    return found


def test_every_room_imports_only_what_the_layout_allows():
    assert violations() == []


def test_the_check_sees_a_forbidden_import(tmp_path, monkeypatch):
    """The rule check is not vacuous: an import from a higher room is reported."""
    modules = project_modules()
    assert "agents.autocomplete.completer" in modules and "glovebox_env.sim.physics" in modules
    bad = tmp_path / "bad.py"
    bad.write_text("from agents.study.effort_study import run_study\nfrom glovebox_env.env import GloveboxEnv\n")
    original = runtime_imports

    def patched(path: Path) -> set[str]:
        if path.name in ("completer.py", "physics.py"):
            return original(bad)
        return original(path)

    monkeypatch.setitem(globals(), "runtime_imports", patched)
    found = violations()
    assert any(line.startswith("agents.autocomplete.completer imports agents.study") for line in found)
    assert any(line.startswith("glovebox_env.sim.physics imports glovebox_env.env") for line in found)
