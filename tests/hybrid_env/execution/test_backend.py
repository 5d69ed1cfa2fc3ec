"""Task functions travel by name: module-level functions only, ``__main__`` by its module."""

from __future__ import annotations

import sys
import types

import execution_tasks as tasks
import pytest

from hybrid_env.execution import TaskFunctionError
from hybrid_env.execution.backend import function_reference, resolve


def test_a_module_level_function_is_found_again_by_its_name() -> None:
    reference = function_reference(tasks.square)
    assert reference == ("execution_tasks", "square") and resolve(reference) is tasks.square


def test_a_function_of_a_module_run_with_python_m_is_found_under_its_module(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    main = types.ModuleType("__main__")
    main.__spec__ = types.SimpleNamespace(name="execution_tasks")  # type: ignore[assignment]
    monkeypatch.setitem(sys.modules, "__main__", main)

    def square(x: int) -> int:
        return x * x

    square.__module__, square.__qualname__ = "__main__", "square"
    assert function_reference(square) == ("execution_tasks", "square")
    main.__spec__ = None
    with pytest.raises(TaskFunctionError, match="run it as python -m"):
        function_reference(square)


def test_lambdas_and_nested_functions_are_refused() -> None:
    def nested(x: int) -> int:
        return x

    for function in (lambda x: x, nested):
        with pytest.raises(TaskFunctionError, match="not a module-level function"):
            function_reference(function)
