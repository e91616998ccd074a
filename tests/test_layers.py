"""The package's layers: plotting draws what it is given (it imports no analysis), and
checks of output paths live with the other output checks; importing the package loads no
heavy library."""

import ast
from pathlib import Path

import pamjoint
from pamjoint import outputs, plotting

SRC = Path(pamjoint.__file__).parent
# what a drawing may use of the package: errors, checks, the joint's geometry and statuses
LEAF_IMPORTS = {"errors", "outputs", "progress", "validate", "joint", "muscle", "status", "units"}


def _package_imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names.add((node.module or "").split(".")[0])
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pamjoint"):
            names.add(node.module.split(".")[1] if "." in node.module else "")
    return names


def test_plotting_imports_no_analysis():
    used = _package_imports(SRC / "plotting.py")
    assert used <= LEAF_IMPORTS, f"plotting imports {sorted(used - LEAF_IMPORTS)}"


def test_the_walk_through_the_imports_finds_analyses():
    """The check above can fail: an analysis module's imports are found."""
    assert "limit_cycle" in _package_imports(SRC / "pneumatics.py")


def test_path_checks_are_output_checks():
    assert not hasattr(plotting, "check_figure_path")
    assert not hasattr(plotting, "check_animation_path")
    assert callable(outputs.check_figure_path) and callable(outputs.check_animation_path)


def test_the_command_line_is_a_package_of_short_modules():
    modules = sorted((SRC / "cli").glob("*.py"))
    assert len(modules) >= 5 and not (SRC / "cli.py").exists()
    for path in modules:
        n = len(path.read_text().splitlines())
        assert n <= 500, f"{path.name} has {n} lines"


def _module_graph() -> dict:
    """pamjoint's modules (first level: ``pamjoint.x``) and the others each imports,
    function-level imports included."""
    graph = {}
    for path in SRC.rglob("*.py"):
        if "firmware" in path.parts:
            continue
        rel = path.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(rel[:-1] if rel[-1] == "__init__" else rel)
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        first = ".".join(name.split(".")[:2])
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                targets = (
                    [target + "." + a.name for a in node.names] if not node.module else [target]
                )
                for t in targets:
                    other = ".".join(t.split(".")[:2])
                    if other != first and other != "pamjoint":
                        graph.setdefault(first, set()).add(other)
    return graph


def _cycle(graph):
    """A cycle of the graph, or None."""
    state = {}

    def visit(v, path):
        state[v] = 1
        for w in graph.get(v, ()):
            if state.get(w) == 1:
                return path[path.index(w) :] + [w]
            if w not in state and (found := visit(w, [*path, w])):
                return found
        state[v] = 2
        return None

    for v in list(graph):
        if v not in state and (found := visit(v, [v])):
            return found
    return None


def test_no_import_loop_between_modules():
    assert _cycle(_module_graph()) is None, " -> ".join(_cycle(_module_graph()))


def test_the_loop_search_finds_a_loop():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def _reads_the_layout(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if module.endswith("layout") or any(a.name == "layout" for a in node.names):
                if "_numerics" in module:
                    return True
    return False


def test_no_module_outside_the_kernels_reads_their_layout():
    """The Python side reads the kernels' vectors by name (pamjoint._numerics.pack,
    pamjoint._numerics.stepping), never by offset."""
    readers = sorted(
        ".".join(path.relative_to(SRC).with_suffix("").parts)
        for path in SRC.rglob("*.py")
        if "_numerics" not in path.parts and _reads_the_layout(path)
    )
    assert not readers, f"these read the kernels' layout: {readers}"


def test_the_layout_check_can_fail(tmp_path):
    for text in ("from ._numerics import layout as L\n", "from .._numerics.layout import NRES\n"):
        (tmp_path / "m.py").write_text(text)
        assert _reads_the_layout(tmp_path / "m.py")
    assert not _reads_the_layout(SRC / "limit_cycle.py")


# what `import pamjoint` must not load: each costs a start-up a cached first cycle can't
# spare (scipy.optimize alone 0.4 s), and is imported where it is used
HEAVY = ("scipy.optimize", "scipy.linalg", "xarray", "matplotlib", "dask", "distributed")


def _loaded_by_import(*names: str) -> list[str]:
    import subprocess
    import sys

    code = (
        f"import sys, {', '.join(names)}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_importing_pamjoint_loads_no_heavy_library():
    assert _loaded_by_import("pamjoint") == []


def test_the_heavy_library_check_can_fail():
    assert "scipy.optimize" in _loaded_by_import("pamjoint", "scipy.optimize")
