"""Host-side tests of the subject of tests/integration/test_architecture.py."""

from __future__ import annotations

import ast
from pathlib import Path

from architecture_common import ROOT, _modules

# Stage of a module -> the stages it may import from (besides its own).
ALLOWED = {
    "errors": set(),
    "version": set(),
    "outdir": {"errors"},
    "pipes": set(),
    "heartbeat": set(),
    "progress": {"heartbeat"},
    "runtime": {"errors", "heartbeat"},
    "kernels": set(),
    "scenario": {"errors"},
    "plots": {"scenario", "driver.extents"},  # extents.csv read by its column names
    "physics": {"errors", "runtime", "kernels", "scenario"},
    "render": {"errors", "pipes", "runtime", "kernels", "scenario", "physics.atmosphere"},
    "driver": {"errors", "outdir", "pipes", "heartbeat", "runtime", "version", "scenario", "plots", "physics",
               "render"},
    "footage": {"errors", "outdir", "progress", "runtime", "scenario", "plots", "render"},
    "validation": {"errors", "outdir", "progress", "scenario", "plots", "physics", "driver"},
    "ensembles": {"errors", "outdir", "progress", "scenario", "plots", "render", "driver", "footage"},
    "bench": {"errors", "runtime", "kernels", "scenario", "physics", "render", "driver"},
}


def _imports(path: Path, known) -> set[str]:
    """taichi_chaff modules imported anywhere in the file (function-level too)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("taichi_chaff"):
            for alias in node.names:  # `from taichi_chaff import runtime` names a module
                sub = f"{node.module}.{alias.name}"
                out.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("taichi_chaff")}
    return out


def _stage(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "top"


GRAPH = {m: _imports(p, _modules()) for m, p in _modules().items()}


def test_stages_import_one_way():
    bad = []
    for mod, deps in GRAPH.items():
        stage = _stage(mod)
        if stage not in ALLOWED:  # cli, the package itself, __main__: may use everything
            continue
        for dep in deps:
            ds = _stage(dep)
            sub = ".".join(dep.split(".")[1:3])
            if ds != stage and ds not in ALLOWED[stage] and sub not in ALLOWED[stage]:
                bad.append(f"{mod} -> {dep}")
    assert not bad, bad


def test_no_import_cycle():
    state: dict[str, int] = {}  # 1 on the current path, 2 done

    def visit(m, path):
        state[m] = 1
        for d in GRAPH.get(m, ()):
            assert state.get(d) != 1, " -> ".join([*path, m, d])
            if d not in state:
                visit(d, [*path, m])
        state[m] = 2

    for m in GRAPH:
        if m not in state:
            visit(m, [])


def test_nothing_reloads_a_module():
    for p in [*(ROOT / "taichi_chaff").rglob("*.py"), *(ROOT / "kernels").glob("*.py")]:
        assert "reload(" not in p.read_text(), p


def _runtime_imports_of_matplotlib(path: Path) -> list[int]:
    """Lines of the file that import matplotlib, but for those under ``if TYPE_CHECKING``."""
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"
                   for n in ast.walk(node)}
    names = lambda n: [a.name for a in n.names] if isinstance(n, ast.Import) else [n.module or ""]  # noqa: E731
    return [n.lineno for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
            and id(n) not in typing_only and any(m.split(".")[0] == "matplotlib" for m in names(n))]


def test_matplotlib_is_imported_in_one_place():
    found = {str(p.relative_to(ROOT)): lines for p in (ROOT / "taichi_chaff").rglob("*.py")
             if (lines := _runtime_imports_of_matplotlib(p))}
    assert list(found) == ["taichi_chaff/plots/backend.py"], found
