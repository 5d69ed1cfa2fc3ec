"""The house rules, checked on the source tree: module sizes, layering, typed and documented APIs.

These read the library's source with :mod:`ast` (nothing is imported), so they cost well under a
second and name every offending module, import or function.
"""

from __future__ import annotations

import ast
import importlib
import statistics
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("hybrid_env", "skills", "optimisation")
MAX_MODULE_LINES = 400
"""No library module may be longer than this (lines)."""
MAX_MEDIAN_LINES = 200
"""The median library module must be shorter than this (lines)."""


def _modules(*packages: str) -> list[Path]:
    return sorted(p for package in packages for p in (ROOT / package).rglob("*.py"))


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _imported(path: Path) -> Iterator[str]:
    """Every module name imported anywhere in ``path`` (top level and inside functions)."""
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def test_library_modules_are_small() -> None:
    sizes = {p.relative_to(ROOT).as_posix(): _lines(p) for p in _modules(*LIBRARY)}
    too_long = {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES}
    assert not too_long, f"modules over {MAX_MODULE_LINES} lines: {too_long}"
    assert statistics.median(sizes.values()) < MAX_MEDIAN_LINES


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        ("skills", ("mujoco", "hybrid_env", "optimisation", "benchmarks", "scripts")),
        ("hybrid_env", ("optimisation", "benchmarks", "scripts")),
        ("optimisation", ("benchmarks", "scripts")),
        ("scripts", ("benchmarks",)),
        ("benchmarks", ("scripts",)),
    ],
)
def test_imports_point_downwards(package: str, forbidden: tuple[str, ...]) -> None:
    upward = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path in _modules(package)
        for name in _imported(path)
        if name.split(".")[0] in forbidden
    ]
    assert not upward, "\n".join(upward)


def test_only_the_physical_adapter_of_optimisation_imports_the_simulator() -> None:
    users = {
        path.relative_to(ROOT).as_posix()
        for path in _modules("optimisation")
        if any(name.split(".")[0] == "hybrid_env" for name in _imported(path))
    }
    assert users and all("physical" in name for name in users), users


def _public_functions(tree: ast.Module) -> Iterator[tuple[str, ast.FunctionDef]]:
    """Public functions and the public methods of public classes, with qualified names."""
    for node in tree.body:
        public = hasattr(node, "name") and not node.name.startswith("_")
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and public:
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and public:
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef) and (
                    not item.name.startswith("_") or item.name == "__init__"
                ):
                    yield f"{node.name}.{item.name}", item


def _untyped(function: ast.FunctionDef) -> list[str]:
    arguments = function.args
    named = [*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs]
    missing = [a.arg for a in named if a.annotation is None and a.arg not in ("self", "cls")]
    missing += [f"*{a.arg}" for a in (arguments.vararg, arguments.kwarg) if a and not a.annotation]
    if function.returns is None:
        missing.append("return")
    return missing


def test_public_functions_are_typed_and_documented() -> None:
    problems = []
    for path in _modules(*LIBRARY):
        for name, function in _public_functions(_tree(path)):
            where = f"{path.relative_to(ROOT)}:{function.lineno} {name}"
            if missing := _untyped(function):
                problems.append(f"{where}: no annotation for {', '.join(missing)}")
            setter = any(
                isinstance(d, ast.Attribute) and d.attr == "setter" for d in function.decorator_list
            )
            if function.name != "__init__" and not setter and ast.get_docstring(function) is None:
                problems.append(f"{where}: no docstring")
    assert not problems, "\n".join(problems)


def test_every_library_module_has_a_docstring() -> None:
    bare = [
        str(p.relative_to(ROOT)) for p in _modules(*LIBRARY) if ast.get_docstring(_tree(p)) is None
    ]
    assert not bare, bare


@pytest.mark.parametrize(
    ("package", "base"),
    [
        ("hybrid_env", "hybrid_env.errors:HybridEnvError"),
        ("skills", "skills.errors:SkillsError"),
        ("optimisation", "optimisation.errors:OptimisationError"),
    ],
)
def test_one_exception_hierarchy_per_package(package: str, base: str) -> None:
    module_name, class_name = base.split(":")
    root = getattr(importlib.import_module(module_name), class_name)
    strays = []
    for path in _modules(package):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        module = importlib.import_module(name)
        for value in vars(module).values():
            if (
                isinstance(value, type)
                and issubclass(value, BaseException)
                and not issubclass(value, Warning)  # a warning category is not an error
                and value.__module__ == name
                and not issubclass(value, root)
            ):
                strays.append(f"{name}.{value.__name__}")
    assert not strays, f"exceptions outside {base}: {strays}"
