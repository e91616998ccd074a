"""The package's layers: plotting draws what it is given (it imports no analysis), and
checks of output paths live with the other output checks."""

import ast
from pathlib import Path

import pamjoint
from pamjoint import outputs, plotting

SRC = Path(pamjoint.__file__).parent
# what a drawing may use of the package: errors, checks, the joint's geometry and statuses
LEAF_IMPORTS = {"errors", "outputs", "validate", "joint", "muscle", "status", "units"}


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
