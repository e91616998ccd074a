"""The package's layers: folders whose imports run down (apps -> atlas -> analysis ->
model -> _numerics), a short top, each public concept in a module of its name, the old
module paths still working with a warning; plotting draws what it is given (it imports no
analysis), and checks of output paths live with the other output checks; importing the
package loads no heavy library."""

import ast
import importlib
import inspect
import sys
from pathlib import Path

import pytest

import pamjoint
from pamjoint import _moved, outputs, plotting

SRC = Path(pamjoint.__file__).parent
# what a drawing may use of the package: errors, checks, the joint's geometry and statuses
LEAF_IMPORTS = {"errors", "outputs", "progress", "validate", "model", "status", "units"}


def _package_imports(path: Path, level: int = 1) -> set[str]:
    """The package's modules ``path`` imports (relative imports at ``level``: 1 for a module
    of the package's top, 2 for one of its sub-packages)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == level:
            names.add((node.module or "").split(".")[0])
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pamjoint"):
            names.add(node.module.split(".")[1] if "." in node.module else "")
    return names


def test_plotting_imports_no_analysis():
    used = set().union(*(_package_imports(p, 2) for p in (SRC / "plotting").glob("*.py")))
    assert used <= LEAF_IMPORTS, f"plotting imports {sorted(used - LEAF_IMPORTS)}"


def test_the_walk_through_the_imports_finds_analyses():
    """The check above can fail: an analysis module's imports are found."""
    assert "limit_cycle" in _package_imports(SRC / "analysis" / "pneumatics.py")
    assert "model" in _package_imports(SRC / "analysis" / "pneumatics.py", 2)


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


LAYERED = ("model", "analysis", "atlas")  # folders whose modules are nodes of their own


def _node(name: str) -> str:
    """The graph's node of module ``name``: a module of a layer (``pamjoint.model.joint``),
    else the first level (``pamjoint.cli``, ``pamjoint._numerics``, ``pamjoint.errors``)."""
    parts = name.split(".")
    return ".".join(parts[:3] if len(parts) > 2 and parts[1] in LAYERED else parts[:2])


def _imports_from():
    """(path, module name, import node, the module it imports from, absolute) for every
    ``from ... import`` in the package, relative ones resolved."""
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(rel[:-1] if rel[-1] == "__init__" else rel)
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    yield path, name, node, ".".join(up + ([node.module] if node.module else []))
                else:
                    yield path, name, node, node.module or ""


def _module_graph() -> dict:
    """pamjoint's modules (nodes as :func:`_node` says) and the others each imports,
    function-level imports included."""
    graph = {}
    for path, name, node, target in _imports_from():
        if "firmware" in path.parts or not node.level:
            continue
        first = _node(name)
        modules = not node.module or target in LAYERED_PACKAGES  # from ..model import x
        targets = [target + "." + a.name for a in node.names] if modules else [target]
        for t in targets:
            other = _node(t)
            if other != first and other != "pamjoint" and other not in LAYERED_PACKAGES:
                graph.setdefault(first, set()).add(other)
    return graph


LAYERED_PACKAGES = {f"pamjoint.{f}" for f in LAYERED}  # their __init__ holds a docstring only
# the layers, top down; a module outside them is a leaf any layer may use
LAYERS = {"cli": 5, "explore": 5, "rig": 5, "report": 5, "claims": 5, "kernels": 5}
LAYERS |= {"atlas": 4, "analysis": 3, "model": 2, "_numerics": 1}
# the imports that run up, each for a reason
UPWARD = {
    # the kernels call the laws' compiled formulas, which live with the laws
    ("pamjoint._numerics", "pamjoint.model.muscle"),
    ("pamjoint._numerics", "pamjoint.model.valve"),
    # the kernels' dispatch on the laws and their cache stamp are built from the registry
    ("pamjoint._numerics", "pamjoint.model.registry"),
    # the inverse's first guesses and the scheduled controller are read off a small atlas
    ("pamjoint.analysis.inverse", "pamjoint.atlas.atlas"),
    ("pamjoint.analysis.control", "pamjoint.atlas.atlas"),
    # the statuses' codes are the kernels' integers, defined beside them
    ("pamjoint.status", "pamjoint._numerics"),
    # the plant protocol's read-back: a joint's orbit is a LimitCycle, a walker's a Gait
    ("pamjoint.model.joint", "pamjoint.analysis.limit_cycle"),
    ("pamjoint.model.walkers", "pamjoint.analysis.gait"),
}


def _layer(name: str):
    parts = name.split(".")
    return LAYERS.get(parts[1]) if len(parts) > 1 else None


def _upward(graph) -> set:
    """The imports of ``graph`` from a layer to a higher one, or from a leaf to a layer
    (plotting may read the models it draws)."""
    found = set()
    for a, targets in graph.items():
        for b in targets:
            la, lb = _layer(a), _layer(b)
            if lb is None or (la is not None and lb <= la):
                continue
            if a in ("pamjoint", "pamjoint.__main__") or (a, lb) == ("pamjoint.plotting", 2):
                continue  # the package re-exports the API; plotting reads the models it draws
            found.add((a, b))
    return found


def test_the_imports_run_down_the_layers():
    up = _upward(_module_graph())
    assert up <= UPWARD, f"imports running up: {sorted(up - UPWARD)}"
    assert UPWARD <= up, f"no longer running up (take them off UPWARD): {sorted(UPWARD - up)}"


def test_the_layer_check_can_fail():
    graph = {"pamjoint.model.joint": {"pamjoint.analysis.limit_cycle"}, "pamjoint.units": set()}
    graph["pamjoint.errors"] = {"pamjoint.atlas.store"}
    assert _upward(graph) == {
        ("pamjoint.model.joint", "pamjoint.analysis.limit_cycle"),
        ("pamjoint.errors", "pamjoint.atlas.store"),
    }


def test_the_top_of_the_package_is_short():
    top = sorted(p.name for p in SRC.glob("*.py"))
    assert len(top) <= 15, f"{len(top)} modules at the top: {top}"
    for folder in (*LAYERED, "_numerics", "cli", "explore", "rig"):
        assert (SRC / folder / "__init__.py").is_file(), folder


@pytest.mark.parametrize(
    "name, module",
    [
        ("atlas", "pamjoint.atlas.atlas"),
        ("continuation", "pamjoint.analysis.continuation"),
        ("envelope", "pamjoint.analysis.envelope"),
        ("design", "pamjoint.analysis.design"),
        ("settings_for", "pamjoint.analysis.inverse"),
        ("find_limit_cycle", "pamjoint.analysis.limit_cycle"),
        ("simulate", "pamjoint.analysis.simulate"),
        ("mean_first_passage", "pamjoint.analysis.robustness"),
        ("Joint", "pamjoint.model.joint"),
    ],
)
def test_each_concept_lives_in_a_module_of_its_name(name, module):
    assert getattr(pamjoint, name).__module__ == module


@pytest.mark.parametrize("old", sorted(_moved.MOVED))
def test_an_old_module_path_works_with_a_warning(old, monkeypatch):
    new = importlib.import_module(f"pamjoint.{_moved.MOVED[old]}")
    _forget(old, monkeypatch)
    spec = new.__spec__
    with pytest.warns(DeprecationWarning, match=f"pamjoint.{old} has moved to {new.__name__}"):
        assert importlib.import_module(f"pamjoint.{old}") is new
    assert new.__spec__ is spec  # the module keeps its own (its relative imports need it)


def _forget(old: str, monkeypatch) -> None:
    """As if ``pamjoint.<old>`` had never been imported (the import machinery keeps a
    module in sys.modules and as an attribute of its package) while the test runs, and
    nothing of the test's import left behind once it ends."""
    name, public = f"pamjoint.{old}", old in pamjoint.__dict__
    monkeypatch.delitem(sys.modules, name, raising=False)
    if public:
        monkeypatch.delattr(pamjoint, old)  # put back when the test ends
    request_cleanup.append((name, old, public))


request_cleanup: list = []


@pytest.fixture(autouse=True)
def _no_old_module_left():
    yield
    while request_cleanup:
        name, old, public = request_cleanup.pop()
        sys.modules.pop(name, None)
        if not public:
            pamjoint.__dict__.pop(old, None)


def test_a_split_module_finds_each_name_in_its_parts(monkeypatch):
    from pamjoint.analysis import gait
    from pamjoint.atlas import gaits
    from pamjoint.model import walkers

    _forget("walking", monkeypatch)
    with pytest.warns(DeprecationWarning, match="pamjoint.walking has moved to pamjoint.model"):
        old = importlib.import_module("pamjoint.walking")
    assert old.PneumaticWalker is walkers.PneumaticWalker and old.find_gait is gait.find_gait
    assert old.gait_atlas is gaits.gait_atlas
    with pytest.raises(AttributeError, match="'pamjoint.walking' has no attribute 'nonesuch'"):
        old.nonesuch  # noqa: B018


def test_an_old_module_is_an_attribute_with_a_warning(monkeypatch):
    _forget("branch", monkeypatch)
    with pytest.warns(DeprecationWarning, match="pamjoint.branch has moved"):
        assert pamjoint.branch.continuation is pamjoint.continuation
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        pamjoint.nonesuch  # noqa: B018


def test_the_public_modules_keep_their_names_without_a_warning():
    for name in ("identify", "pneumatics", "presets", "synthetic", "valve", "plotting"):
        assert inspect.ismodule(getattr(pamjoint, name))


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
    """No loop but through the few imports that run up the layers (UPWARD, each made where
    it is used, inside a function)."""
    graph = {a: {b for b in bs if (a, b) not in UPWARD} for a, bs in _module_graph().items()}
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_the_imports_that_run_up_are_made_inside_functions():
    for a, b in (
        UPWARD
        - {("pamjoint._numerics", "pamjoint.model.muscle")}
        - {
            ("pamjoint._numerics", "pamjoint.model.valve"),
            ("pamjoint._numerics", "pamjoint.model.registry"),
            ("pamjoint.status", "pamjoint._numerics"),
        }
    ):
        path = SRC.parent.joinpath(*a.split(".")).with_suffix(".py")
        tree = ast.parse(path.read_text())
        top = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
        assert not any(b.rsplit(".", 1)[-1] in ast.unparse(n) for n in top), (a, b)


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
    pamjoint._numerics.stepping), never by offset; the kernels' own sources (a muscle
    law's compiled parts among them) do."""
    from pamjoint._numerics import kernel_sources

    compiled = set(kernel_sources())
    readers = sorted(
        ".".join(path.relative_to(SRC).with_suffix("").parts)
        for path in SRC.rglob("*.py")
        if "_numerics" not in path.parts and path not in compiled and _reads_the_layout(path)
    )
    assert not readers, f"these read the kernels' layout: {readers}"


def test_the_layout_check_can_fail(tmp_path):
    for text in ("from ._numerics import layout as L\n", "from .._numerics.layout import NRES\n"):
        (tmp_path / "m.py").write_text(text)
        assert _reads_the_layout(tmp_path / "m.py")
    assert not _reads_the_layout(SRC / "analysis" / "limit_cycle.py")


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


def test_the_architecture_page_names_every_module_of_the_layers():
    page = (Path(__file__).resolve().parent.parent / "docs" / "architecture.md").read_text()
    for folder in LAYERED:
        for path in sorted((SRC / folder).glob("[!_]*.py")):
            assert f"`{path.stem}`" in page, f"docs/architecture.md does not name {path}"


def test_the_kernels_hold_codes_not_sentences():
    """Status wording lives outside the compiled code: no kernel source names a status or
    says its sentence (pamjoint.status is not among them)."""
    from pamjoint._numerics import kernel_sources
    from pamjoint.status import STATUSES

    sources = {p: p.read_text() for p in kernel_sources()}
    assert SRC / "status.py" not in sources
    for status in STATUSES:
        for path, text in sources.items():
            assert status.sentence not in text, f"{path} says {status.name}'s sentence"
            assert f'"{status.name}"' not in text, f"{path} names {status.name}"


def _private_imports() -> list[tuple[str, str]]:
    """(importing module, imported name) for every import of another module's ``_name``."""
    found = []
    for _, name, node, base in _imports_from():
        if node.level or base.startswith("pamjoint"):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append((name, f"{base}.{alias.name}"))
    return sorted(found)


def test_private_stays_private():
    """At most five imports of another module's private name, each deliberate: the package
    installs its old paths' finder, the tiers hold back the compile notice of their
    package (while ``compile_kernels`` says what it compiles), the tiers' server runs as
    its package's __main__."""
    found = _private_imports()
    assert found == [
        ("pamjoint", "pamjoint._moved"),
        ("pamjoint._numerics.tiers", "pamjoint._numerics._noticed"),
        ("pamjoint._numerics.tiers.__main__", "pamjoint._numerics.tiers._serve"),
    ], found


def test_every_plant_keeps_the_protocol():
    """The joint, both walkers and a plant defined in a test file only keep the one
    protocol the analyses use (pamjoint.model.plant)."""
    from pamjoint.model.plant import Plant, lacking

    from . import spring_pendulum as spring

    plants = (pamjoint.Joint(), pamjoint.SimplestWalker(), pamjoint.PneumaticWalker())
    for model in (*plants, spring.SpringPendulum()):
        assert isinstance(model, Plant) and lacking(model) == [], type(model).__name__
    assert lacking(object()) == ["par_for", "orbit_from", "replace", "dataclass fields"]


PLANT_CLASSES = {"Joint", "SimplestWalker", "PneumaticWalker", "KneedWalker"}
PLANT_KINDS = {"joint", "walker"}
PLANT_PROBES = {"pulse_for", "joint", "walker", "amplitude_rad", "amplitude_deg", "leg_length"}


def _plant_questions(source: str) -> list[int]:
    """The lines of ``source`` that ask which plant a value is: isinstance against a
    plant's class, a comparison with a plant's kind, hasattr for one plant's part."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.args:
            name, args = node.func.id, node.args
            if name == "isinstance" and len(args) == 2:
                names = {n.id for n in ast.walk(args[1]) if isinstance(n, ast.Name)}
                if names & PLANT_CLASSES:
                    lines.append(node.lineno)
            elif name == "hasattr" and len(args) == 2 and isinstance(args[1], ast.Constant):
                if args[1].value in PLANT_PROBES:
                    lines.append(node.lineno)
        elif isinstance(node, ast.Compare):
            values = [node.left, *node.comparators]
            if any(isinstance(v, ast.Constant) and v.value in PLANT_KINDS for v in values):
                lines.append(node.lineno)
    return sorted(lines)


def test_the_analyses_ask_which_plant_they_hold_in_at_most_two_places():
    """Every plant reaches the analyses and the atlas through the protocol; where one must
    ask which plant it holds, a comment says why."""
    found = []
    for folder in ("analysis", "atlas"):
        for path in sorted((SRC / folder).glob("*.py")):
            text = path.read_text().splitlines()
            for line in _plant_questions("\n".join(text)):
                context = " ".join(text[max(0, line - 4) : line])
                assert "#" in context, f"{path.name}:{line} asks without saying why"
                found.append(f"{folder}/{path.name}:{line}")
    assert len(found) <= 2, found


def test_the_plant_question_check_can_fail():
    source = (
        "if isinstance(p, Joint | PneumaticWalker): pass\n"
        "k = c.kind == 'walker'\n"
        "h = hasattr(o, 'amplitude_rad')\n"
        "fine = isinstance(s, Pulse) or hasattr(q, 'tocsc') or kind == 'cycle'\n"
    )
    assert _plant_questions(source) == [1, 2, 3]


def test_no_module_over_800_lines():
    long = {
        str(p.relative_to(SRC)): n
        for p in SRC.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 800
    }
    assert not long, f"modules over 800 lines: {long}"


def test_every_relative_import_names_a_module_of_the_package():
    """After a module moves, an import inside a function still naming its old neighbour
    fails only when that function runs: every relative import is checked here."""
    wrong = []
    for path, _, node, target in _imports_from():
        if not node.level:
            continue
        if "_numerics/engine" in path.as_posix() and node.module == "model":
            continue  # the engine's template: .model is the plant bound at load
        file = SRC.parent.joinpath(*target.split("."))
        if not (file.with_suffix(".py").is_file() or (file / "__init__.py").is_file()):
            wrong.append(f"{path.relative_to(SRC)}:{node.lineno}")
    assert not wrong, f"relative imports of no module: {wrong}"
