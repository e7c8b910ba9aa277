"""Shape rules a newcomer can rely on: every module says what it is for, no function is huge.

A function's length counts its body from the first statement after the docstring to its last
line, so a long signature (typer option declarations) or a long docstring does not count.
Nested functions are measured on their own as well as inside their parent.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = ROOT / "spibot"
MAX_FUNCTION_LINES = 80


def source_files() -> list[Path]:
    return sorted(PACKAGE_DIR.rglob("*.py"))


def parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from the first statement after the docstring to the end of the function."""
    body = node.body
    if ast.get_docstring(node, clean=False) is not None:
        body = body[1:]
    if not body:
        return 0
    assert node.end_lineno is not None
    return node.end_lineno - body[0].lineno + 1


def long_functions(tree: ast.Module) -> list[tuple[int, str, int]]:
    """(line, qualified name, body lines) of every function over the limit."""
    found: list[tuple[int, str, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                if (n := body_lines(child)) > MAX_FUNCTION_LINES:
                    found.append((child.lineno, name, n))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def test_no_function_is_longer_than_80_lines():
    problems = [
        f"{path.relative_to(ROOT)}:{line} {name}: {n} lines"
        for path in source_files()
        for line, name, n in long_functions(parse(path))
    ]
    if problems:
        pytest.fail(
            f"functions over {MAX_FUNCTION_LINES} lines (body after the docstring):\n  "
            + "\n  ".join(problems),
            pytrace=False,
        )


def test_every_module_has_a_docstring():
    missing = [
        str(path.relative_to(ROOT))
        for path in source_files()
        if not (ast.get_docstring(parse(path)) or "").strip()
    ]
    if missing:
        pytest.fail("modules without a docstring:\n  " + "\n  ".join(missing), pytrace=False)


# --- the checker itself ---------------------------------------------------------------------


def test_length_ignores_signature_and_docstring_and_sees_nested_functions():
    inner_body = "".join(f"            x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    source = (
        "def short(\n" + "".join(f"    option_{i}: int = {i},\n" for i in range(40)) + "):\n"
        '    """Doc\n\n    more doc\n    """\n'
        "    return 1\n\n\n"
        "class Box:\n"
        "    def long(self):\n"
        "        def inner():\n" + inner_body + "            return 0\n"
        "        return inner\n"
    )
    found = long_functions(ast.parse(source))
    assert [(name, n) for _, name, n in found] == [
        ("Box.long", MAX_FUNCTION_LINES + 3),
        ("Box.long.inner", MAX_FUNCTION_LINES + 1),
    ]
