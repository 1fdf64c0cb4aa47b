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


@pytest.mark.parametrize("path", CORE, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_core_module_neither_prints_nor_touches_files(path):
    calls = _io_calls(ast.parse(path.read_text(encoding="utf-8")))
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
