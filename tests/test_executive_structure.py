"""The executive's structure: reactors post goals only to the one just below; imports one way."""

from __future__ import annotations

import ast
from pathlib import Path

import athlete_opt.executive as ex_pkg

PKG = Path(ex_pkg.__file__).resolve().parent
CHAIN = ["route", "chassis", "move", "cspace"]


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports (``from a.b import c`` gives a.b and a.b.c)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def test_each_reactor_imports_only_the_reactor_just_below():
    for k, name in enumerate(CHAIN):
        mods = imports(PKG / "reactors" / f"{name}.py")
        prefix = "athlete_opt.executive.reactors."
        reactors = {m[len(prefix) :].split(".")[0] for m in mods if m.startswith(prefix)}
        reactors -= {"handoff"}
        below = set(CHAIN[k + 1 : k + 2])
        assert reactors == below, (name, reactors)
        # and never the executive (which sits above all of them)
        assert "athlete_opt.executive.executive" not in mods, name


def test_the_context_and_lower_modules_import_no_reactor_and_no_executive():
    lower = ("context", "link", "signals", "settings", "result", "plandb", "planlog", "operator")
    for name in lower:
        mods = imports(PKG / f"{name}.py")
        assert not any(m.startswith("athlete_opt.executive.reactors") for m in mods), name
        assert "athlete_opt.executive.executive" not in mods, name
    # nothing below the executive imports it (DESIGN: imports point down the list)
    root = PKG.parent
    for sub in ("sim", "moves", "chassis", "route", "trajectory", "stability", "footholds"):
        # a module or a package of that name, whichever the tree holds
        single = root / f"{sub}.py"
        paths = [single] if single.is_file() else sorted((root / sub).rglob("*.py"))
        assert paths, sub
        for p in paths:
            assert not any(m.startswith("athlete_opt.executive") for m in imports(p)), p


def test_no_reactor_is_typed_any_at_a_level_boundary():
    # the hand-offs are typed: the goals and outcomes, not Any
    for name in CHAIN:
        tree = ast.parse((PKG / "reactors" / f"{name}.py").read_text())
        fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "achieve")
        assert ast.unparse(fn.args.args[1].annotation).endswith("Goal"), name
        assert ast.unparse(fn.returns) == "Outcome", name
