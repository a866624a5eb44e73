"""Imports flow one way: cli -> pipeline -> stages -> design | mechanics | materials | geometry | export -> units, errors, enums, tasks."""

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "fabgen"

# what each part of the package may import from fabgen (anything below it in the chain)
LEAVES = {"units", "errors", "enums", "tasks"}
ALLOWED = {
    "units": set(),
    "tasks": set(),
    "errors": set(),
    "enums": set(),
    "materials": LEAVES | {"materials"},
    "mechanics": LEAVES | {"mechanics"},
    "geometry": LEAVES | {"geometry"},
    "export": LEAVES | {"export", "materials"},  # the whole-layer rule of materials/process.py
    "manifest": LEAVES | {"manifest", "geometry"},  # the shape records only: see ONLY_SUBMODULES
    "design": LEAVES | {"design", "materials", "geometry"},  # shapes only: see ONLY_SUBMODULES
    "solution": LEAVES | {"design", "materials", "mechanics", "geometry"},  # pure shapes only
    "drawing": LEAVES | {"mechanics", "export", "manifest"},
    "validation": LEAVES | {"validation", "geometry", "export", "mechanics", "manifest"},
    "assembly": LEAVES | {"design", "mechanics", "geometry", "manifest"},
    "instructions": LEAVES | {"design", "geometry", "manifest"},
    "masses": LEAVES | {"geometry", "export", "mechanics"},  # every part's mass: mesh and fill
    "loads": LEAVES | {"manifest", "mechanics"},  # the manifest's loads record
    "fabrication": LEAVES | {"fabrication", "design", "mechanics", "solution", "geometry", "export",
                             "manifest",
                             "masses", "loads", "assembly", "instructions"},
    # the tolerance stage samples the play the assembly's fit and pins leave (fabgen.assembly)
    "tolerance": LEAVES | {"design", "materials", "mechanics", "geometry", "solution", "manifest",
                           "assembly"},
    # the calibration stage builds its coupons' plates with fabrication's own print_files
    "calibration": LEAVES | {"calibration", "design", "materials", "mechanics", "solution", "fabrication",
                             "geometry", "export", "manifest"},
    "sheet": LEAVES | {"geometry", "export", "manifest", "mechanics"},
    "simulation": LEAVES | {"simulation", "design", "mechanics", "export", "manifest"},  # MuJoCo
    "pipeline": LEAVES | {"pipeline", "design", "solution", "fabrication", "drawing", "validation",
                          "export", "manifest", "simulation", "calibration", "sheet", "tolerance",
                          "masses"},
    "sweep": LEAVES | {"sweep", "pipeline", "design"},  # runs builds on an engine, rows to a table
    "cli": LEAVES | {"cli", "pipeline", "sweep"},
    "__init__": LEAVES | {"design", "pipeline"},
    "__main__": {"cli"},
}
# where a layer may reach into a package only for some of its modules
ONLY_SUBMODULES = {("manifest", "geometry"): {"fabgen.geometry.shapes"},
                   ("solution", "geometry"): {"fabgen.geometry.shapes", "fabgen.geometry.contact"},
                   ("tolerance", "geometry"): {"fabgen.geometry.shapes"},
                   ("design", "geometry"): {"fabgen.geometry.shapes"}}  # what a link can be, at load
THIRD_PARTY_ONLY_IN = {"manifold3d": {"geometry"}, "typer": {"cli"}, "rich": {"cli"},
                       "yaml": {"design"}, "matplotlib": {"export"}, "trimesh": {"export"},
                       "scipy": {"mechanics"}, "mujoco": {"simulation"},
                       "dask": {"sweep"}, "distributed": {"sweep"}, "cv2": {"calibration"}}


def layer(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return parts[0]


def imports(path: Path):
    tree = ast.parse(path.read_text())
    package = path.relative_to(ROOT).with_suffix("").parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ((node.module,) if node.module else ()))
            else:
                target = node.module or ""
            yield target
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name


MODULES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(PACKAGE)) for p in MODULES])
def test_imports_flow_one_way(path):
    own = layer(path)
    for target in imports(path):
        top = target.split(".")
        if top[0] == "fabgen" and len(top) > 1:
            assert top[1] in ALLOWED[own], f"{path.name} ({own}) imports {target}"
            only = ONLY_SUBMODULES.get((own, top[1]))
            assert only is None or target in only, f"{path.name} ({own}) imports {target}"
        elif top[0] in THIRD_PARTY_ONLY_IN:
            assert own in THIRD_PARTY_ONLY_IN[top[0]], f"{path.name} ({own}) imports {target}"


def test_only_the_cli_prints():
    for path in MODULES:
        if layer(path) == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("print", "exit"):
                pytest.fail(f"{path.relative_to(ROOT)} calls {node.func.id}()")


def test_only_the_pipeline_writes_files():
    writers = ("write_bytes", "write_text", "mkdir", "rmtree", "mkdtemp", "mkstemp", "savefig")
    for path in MODULES:
        if layer(path) == "pipeline":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            renames = (isinstance(node, ast.Attribute) and node.attr in ("replace", "rename")
                       and getattr(node.value, "id", None) == "os")
            if renames or (isinstance(node, ast.Attribute) and node.attr in writers
                           and not (node.attr == "savefig" and layer(path) == "export")):
                pytest.fail(f"{path.relative_to(ROOT)} uses .{node.attr}")
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "open":
                pytest.fail(f"{path.relative_to(ROOT)} calls open()")


def test_no_module_over_450_lines_and_no_function_over_80():
    """The code-health rule: every module of fabgen/ fits in 450 lines, every function in 80."""
    for path in MODULES:
        text = path.read_text()
        lines = text.count("\n")
        assert lines <= 450, f"{path.relative_to(ROOT)} has {lines} lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                assert length <= 80, f"{path.relative_to(ROOT)}: {node.name} has {length} lines"


def _loaded_after(statement: str) -> set[str]:
    import subprocess
    import sys

    script = f"import sys; sys.path.insert(0, {str(ROOT)!r}); {statement}; print(' '.join(sys.modules))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    return {name for name in done.stdout.split() if name.startswith("fabgen")}


def test_validate_loads_the_checks_but_no_stage_that_makes_files():
    """``fabgen validate`` (the package's lazy names, PEP 562) imports no solve, mesh or plate stage."""
    loaded = _loaded_after("import fabgen; from fabgen.pipeline import validate; fabgen.validate")
    assert {"fabgen.validation", "fabgen.pipeline.checking"} <= loaded
    makers = {"fabgen.solution", "fabgen.fabrication", "fabgen.design", "fabgen.sheet", "fabgen.simulation",
              "fabgen.pipeline.building", "fabgen.masses", "fabgen.drawing"}
    assert not loaded & makers, sorted(loaded & makers)


def test_every_public_name_of_the_package_and_the_pipeline_resolves():
    import fabgen
    import fabgen.pipeline

    for module in (fabgen, fabgen.pipeline):
        for name in module.__all__:
            assert getattr(module, name) is not None, f"{module.__name__}.{name}"
        with pytest.raises(AttributeError):
            module.no_such_name  # noqa: B018
    assert fabgen.build is fabgen.pipeline.build and fabgen.validate is fabgen.pipeline.validate
