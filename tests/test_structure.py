"""The layering and size rules of docs/ARCHITECTURE.md, checked on the source itself."""

import ast
import io
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pacing"
OUTER = ("io", "cli", "report", "plots")
"""Packages of the outer layers: they may read and write files, print and draw."""
ENTRY = ("__init__.py", "__main__.py", "api.py")
"""The package's own entry points, above every layer (the exports, ``python -m pacing``, the
verbs that accept paths). Everything else in ``pacing/`` is the core."""
FORBIDDEN = ("pacing.io", "pacing.cli", "pacing.report", "pacing.plots", "matplotlib")
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 500


def _modules():
    return sorted(PACKAGE.rglob("*.py"))


def _is_core(path: Path) -> bool:
    relative = path.relative_to(PACKAGE)
    return relative.parts[0] not in OUTER and str(relative) not in ENTRY


def _imported(tree: ast.AST, path: Path) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = path.relative_to(PACKAGE.parent).with_suffix("").parts[: -node.level]
                module = ".".join((*base, node.module or ""))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def _code_lines(source: str) -> set[int]:
    """Line numbers holding code: not blank, not comments, not docstrings."""
    lines = set()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type in (
            tokenize.COMMENT,
            tokenize.NL,
            tokenize.NEWLINE,
            tokenize.INDENT,
            tokenize.DEDENT,
            tokenize.ENDMARKER,
        ):
            continue
        lines.update(range(token.start[0], token.end[0] + 1))
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            value = body[0].value
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                lines.difference_update(range(body[0].lineno, body[0].end_lineno + 1))
    return lines


CORE = [p for p in _modules() if _is_core(p)]
FILE_WRITER = PACKAGE / "_atomic.py"
"""The core's one module that opens files: the atomic writer the outer layers write through."""


@pytest.mark.parametrize("path", CORE, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_core_module_stays_out_of_the_outer_layers(path):
    imported = _imported(ast.parse(path.read_text(encoding="utf-8")), path)
    bad = sorted(n for n in imported if any(n == f or n.startswith(f + ".") for f in FORBIDDEN))
    assert not bad, f"{path.name} (core) imports {bad}"


def test_the_rule_catches_a_lazy_import(tmp_path):
    # the walk sees imports inside functions too
    tree = ast.parse("def f():\n    from pacing.io.power import read_power_file\n")
    assert "pacing.io.power" in _imported(tree, PACKAGE / "simulation.py")


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_functions_and_modules_are_short(path):
    source = path.read_text(encoding="utf-8")
    code = _code_lines(source)
    assert len(code) <= MAX_MODULE_LINES, f"{path.name}: {len(code)} lines of code"
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            n = len(code.intersection(range(node.lineno, node.end_lineno + 1)))
            assert n <= MAX_FUNCTION_LINES, f"{path.name}:{node.lineno} {node.name}: {n} lines"


FILE_METHODS = ("write_text", "read_text", "write_bytes", "read_bytes")
"""Methods of ``pathlib.Path`` that read or write a file."""


def _io_calls(tree: ast.AST) -> list[str]:
    """``print(``, ``open(`` and ``.read_text(``-like calls in ``tree``, as ``"name:line"``."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if isinstance(func, ast.Name) and func.id in ("print", "open"):
            found.append((node.lineno, node.col_offset, func.id))
        elif isinstance(func, ast.Attribute) and func.attr in (*FILE_METHODS, "open"):
            found.append((node.lineno, node.col_offset, f".{func.attr}"))
    return [f"{name}:{line}" for line, _, name in sorted(found)]


OPENS_FILES = ("_cache_files.py",)
"""Core modules allowed ``os.open``: the compiled caches' checksums and fsyncs (only)."""


@pytest.mark.parametrize(
    "path", [p for p in CORE if p != FILE_WRITER], ids=lambda p: str(p.relative_to(PACKAGE))
)
def test_core_module_neither_prints_nor_touches_files(path):
    calls = _io_calls(ast.parse(path.read_text(encoding="utf-8")))
    if str(path.relative_to(PACKAGE)) in OPENS_FILES:
        calls = [c for c in calls if not c.startswith(".open:")]
    assert not calls, f"{path.name} (core) calls {calls}"


def test_the_io_rule_catches_prints_and_file_calls():
    source = (
        "def f(path, log):\n"
        "    print('x')\n"
        "    with open(path) as file:\n"
        "        file.read()\n"
        "    path.write_text('y')\n"
        "    return path.with_suffix('.csv').read_bytes(), log.open()\n"
    )
    assert _io_calls(ast.parse(source)) == [
        "print:2", "open:3", ".write_text:5", ".read_bytes:6", ".open:6"
    ]  # fmt: skip
    # a method merely named like them on another object, or a string, is not a call to them
    assert _io_calls(ast.parse("text = 'print(1)'\nvalues.reader()\n")) == []


# --------------------------------------------------------------------------------------------
# The layers of docs/ARCHITECTURE.md, import by import

LAYERS = (
    (
        "pacing._arguments",
        "pacing._atomic",
        "pacing._backend",
        "pacing._cache_files",
        "pacing._cache_lock",
        "pacing._function_cache",
        "pacing._pool",
        "pacing._gcc",
        "pacing._version",
        "pacing.cluster",
    ),
    ("pacing.model", "pacing.frames"),
    ("pacing.problem",),
    (
        "pacing.profile",
        "pacing.slip",
        "pacing.ride",
        "pacing.ridden",
        "pacing.changes",
        "pacing.steps",
        "pacing.scenarios",
        "pacing.neighbours",
    ),
    ("pacing.integrate", "pacing.postprocess", "pacing.peak_power"),
    ("pacing.paper", "pacing.simulation"),
    ("pacing.optimal",),
    ("pacing.team", "pacing.calibration", "pacing.cp", "pacing.effort", "pacing.measurement"),
    ("pacing.sensitivity", "pacing.sweeps", "pacing.comparison"),
    ("pacing.workouts",),
    ("pacing.io",),
    ("pacing.api", "pacing.analysis"),
    ("pacing.plots", "pacing.report"),
    ("pacing.cli", "pacing.__main__", "pacing"),
)
"""Bottom to top: a module imports from its own layer or the ones below, never above."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in _modules()}


def _layer(module: str) -> int:
    """Index in :data:`LAYERS` of the longest prefix naming ``module``."""
    best, length = None, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > length:
                best, length = i, len(prefix)
    assert best is not None, f"{module} is in no layer of LAYERS: add it where it belongs"
    return best


def _edges(module: str) -> set[str]:
    """The package's modules that ``module`` imports, at any depth (lazy and TYPE_CHECKING too).

    ``from pacing.x import y`` is an edge to ``pacing.x.y`` when that is a module, else to
    ``pacing.x`` (the module, or the package's ``__init__``).
    """
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    edges = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            edges.update(a.name for a in node.names if a.name in MODULES)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in MODULES:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                edges.add(sub if sub in MODULES else node.module)
    edges.discard(module)
    return edges


GRAPH = {m: _edges(m) for m in MODULES}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_imports_only_its_layer_and_below(module):
    above = sorted(m for m in GRAPH[module] if _layer(m) > _layer(module))
    assert not above, f"{module} (layer {_layer(module)}) imports {above} from above it"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_at_run_time_or_in_type_checking():
    assert _cycles(GRAPH) == []


def test_the_cycle_rule_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def _folder(module: str) -> str:
    path = MODULES[module]
    return _module_name(path.parent / "__init__.py")


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_crosses_a_folder(module):
    # a private module or name of a folder serves that folder and the folders inside it
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    here = _folder(module)
    crossing = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module):
            continue
        if node.module not in MODULES:
            continue
        for alias in node.names:
            target = f"{node.module}.{alias.name}"
            target = target if target in MODULES else node.module
            home = _folder(target)
            private = alias.name.startswith("_") or target.rsplit(".", 1)[-1].startswith("_")
            if private and not (here == home or here.startswith(home + ".")):
                crossing.append(f"{node.module}.{alias.name}")
    assert not crossing, f"{module} reaches private names of another folder: {crossing}"


def test_no_module_is_over_500_lines():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


def test_no_flat_family_of_modules_sharing_a_prefix():
    # team_*.py or calibration_*.py beside each other belong in a folder of their own
    families: dict[tuple[Path, str], list[str]] = {}
    for path in _modules():
        if path.stem.startswith("_"):
            continue
        families.setdefault((path.parent, path.stem.split("_")[0]), []).append(path.stem)
    flat = {f"{d.name}/{k}_*": v for (d, k), v in families.items() if len(v) > 1}
    assert not flat, flat


def test_every_package_ships():
    # pyproject.toml lists the packages (problems/ is mapped into pacing.problems)
    import tomllib

    listed = set(
        tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"][
            "packages"
        ]
    )
    tree = {_module_name(p) for p in PACKAGE.rglob("__init__.py")}
    assert listed - {"pacing.problems", "pacing.problems.velodromes"} == tree
    assert (PACKAGE.parent / "problems" / "default.toml").is_file()
