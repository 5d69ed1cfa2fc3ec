"""Behaviour trees over options (py_trees), defined in YAML.

The published system sequences its skills with a behaviour tree (BehaviorTree.CPP). Here the
leaves are :class:`OptionBehaviour` (runs an option of an :class:`~skills.options.OptionProvider`
tick by tick) and :class:`ConditionBehaviour` (a named predicate); the composites are py_trees'
sequences and selectors (fallbacks) with memory, a retry decorator, and a recovery node.

Tree files (YAML)::

    version: 1
    kind: behaviour_tree
    name: assembly
    root:
      sequence: assemble            # or fallback: NAME, with children: [...]
      children:
        - retry: reach_grasp        # re-runs (re-plans) its child after a failure
          attempts: 2
          child: {option: reach(grasp)}
        - condition: block_grasped
        - recover: place            # on the child's failure, run the recovery, then fail
          child: {option: fine(place)}
          recovery: {option: retreat(up)}

A ``recover`` node fails whenever its child fails, after running its recovery (which leaves the
robot where a retry above it can start again: moved away from the block); the tree's reason is
then the child's, not the recovery's. Wrapped in a ``retry``, it gives a bounded
retreat-and-try-again.

A run ticks the tree until the root succeeds or fails, or a tick limit is hit (then it fails:
a tree never hangs), and logs every tick's leaf statuses and the options' reasons.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import py_trees
import yaml
from pydantic import Discriminator, Field, Tag

from skills.errors import FileFormatError, SkillsError
from skills.fileio import atomic_write_text
from skills.options import Option, OptionProvider, OptionResult, OptionStatus
from skills.schema import Issue, StrictModel, validate
from skills.schema_types import Accepts

TREE_KIND = "behaviour_tree"
TREE_VERSION = 1
NODE_KINDS = ("sequence", "fallback", "retry", "recover", "option", "condition")
"""The keys that name a node's kind; a node has exactly one of them."""
_STATUS = {
    OptionStatus.RUNNING: py_trees.common.Status.RUNNING,
    OptionStatus.SUCCESS: py_trees.common.Status.SUCCESS,
    OptionStatus.FAILURE: py_trees.common.Status.FAILURE,
}


class TreeSpecError(SkillsError, ValueError):
    """An invalid tree definition."""


@dataclass
class TickRecord:
    """One leaf's status at one tick: (tick, leaf name, status, reason)."""

    tick: int
    leaf: str
    status: str
    reason: str


class OptionBehaviour(py_trees.behaviour.Behaviour):
    """A leaf that runs one option: initiation check and start on entry, a step per tick.

    Args:
        name: the option's name, as the provider knows it (e.g. ``"reach(grasp)"``).
        provider: where the option comes from.
        log: where to append the leaf's final status and reason.
    """

    def __init__(self, name: str, provider: OptionProvider, log: list[TickRecord]) -> None:
        super().__init__(name=name)
        self._provider = provider
        self._log = log
        self._option: Option | None = None
        self._first: OptionResult | None = None
        self.tick_count = 0

    def initialise(self) -> None:
        """Create the option, check it may start, start it."""
        self._option = self._provider.option(self.name)
        check = self._option.can_start()
        self._first = check if check.status is OptionStatus.FAILURE else self._option.start()

    def update(self) -> py_trees.common.Status:
        """Step the option (or report how it ended at its start: it could not start, or had
        nothing to do)."""
        assert self._option is not None and self._first is not None
        result = self._first if self._first.done else self._option.step()
        if result.done:
            self._log.append(
                TickRecord(self.tick_count, self.name, result.status.value, result.reason)
            )
            self.feedback_message = result.reason
        return _STATUS[result.status]

    def terminate(self, new_status: py_trees.common.Status) -> None:
        """Abort a running option that the tree pre-empts."""
        pre_empted = new_status == py_trees.common.Status.INVALID
        if (
            pre_empted
            and self._option is not None
            and self.status == py_trees.common.Status.RUNNING
        ):
            self._option.abort()
        if new_status != py_trees.common.Status.RUNNING:
            self._option = None
            self._first = None


class ConditionBehaviour(py_trees.behaviour.Behaviour):
    """A leaf that evaluates a named condition: SUCCESS if it holds, else FAILURE."""

    def __init__(self, name: str, provider: OptionProvider, log: list[TickRecord]) -> None:
        super().__init__(name=name)
        self._provider = provider
        self._log = log
        self.tick_count = 0

    def update(self) -> py_trees.common.Status:
        """Evaluate the condition."""
        holds = self._provider.condition(self.name)
        status = py_trees.common.Status.SUCCESS if holds else py_trees.common.Status.FAILURE
        self._log.append(TickRecord(self.tick_count, self.name, status.value.lower(), ""))
        return status


@dataclass
class AssemblyTree:
    """A built tree with its tick log.

    Attributes:
        name: the tree's name.
        root: the root behaviour.
        log: leaf results in order (options when they finish, conditions when evaluated).
    """

    name: str
    root: py_trees.behaviour.Behaviour
    log: list[TickRecord] = field(default_factory=list)

    def leaves(self) -> list[py_trees.behaviour.Behaviour]:
        """Every leaf behaviour."""
        return [
            b
            for b in self.root.iterate()
            if not b.children and not isinstance(b, py_trees.decorators.Decorator)
        ]


@dataclass(frozen=True)
class TreeRun:
    """The end of a tree run.

    Attributes:
        status: ``"success"`` or ``"failure"``.
        ticks: how many ticks it took.
        reason: why it ended (the last failing leaf's reason, or the tick limit).
        log: the leaf results.
    """

    status: str
    ticks: int
    reason: str
    log: tuple[TickRecord, ...]

    @property
    def success(self) -> bool:
        """Whether the root succeeded."""
        return self.status == "success"


NodeName = Annotated[str, Field(min_length=1)]
"""A node's name: the option or condition it runs, or the composite's label."""


class OptionNode(StrictModel, frozen=True):
    """A leaf that runs the option ``option``."""

    option: NodeName


class ConditionNode(StrictModel, frozen=True):
    """A leaf that evaluates the condition ``condition``."""

    condition: NodeName


class RetryNode(StrictModel, frozen=True):
    """A decorator named ``retry`` that re-runs ``child`` up to ``attempts`` times."""

    retry: NodeName
    attempts: int = Field(ge=1)
    child: Node


class RecoverNode(StrictModel, frozen=True):
    """A node named ``recover`` that runs ``child``; when it fails, runs ``recovery`` and fails
    (whether the recovery succeeds or not)."""

    recover: NodeName
    child: Node
    recovery: Node


class SequenceNode(StrictModel, frozen=True):
    """A sequence (with memory) named ``sequence``."""

    sequence: NodeName
    children: list[Node] = Field(min_length=1)


class FallbackNode(StrictModel, frozen=True):
    """A fallback (a selector with memory) named ``fallback``."""

    fallback: NodeName
    children: list[Node] = Field(min_length=1)


def _node_kind(spec: object) -> str | None:
    kinds = [k for k in NODE_KINDS if k in spec] if isinstance(spec, Mapping) else []
    return kinds[0] if len(kinds) == 1 else None


Node = Annotated[
    Annotated[SequenceNode, Tag("sequence")]
    | Annotated[FallbackNode, Tag("fallback")]
    | Annotated[RetryNode, Tag("retry")]
    | Annotated[RecoverNode, Tag("recover")]
    | Annotated[OptionNode, Tag("option")]
    | Annotated[ConditionNode, Tag("condition")],
    Discriminator(_node_kind),
    Accepts(f"a node: a mapping with exactly one of {', '.join(NODE_KINDS)}"),
]
"""One node of a tree, told apart by which of :data:`NODE_KINDS` it has."""


class TreeFile(StrictModel, frozen=True):
    """A tree file (see the module documentation)."""

    kind: Literal[TREE_KIND]
    version: Literal[TREE_VERSION]
    name: str
    root: Node


RetryNode.model_rebuild()
RecoverNode.model_rebuild()
SequenceNode.model_rebuild()
FallbackNode.model_rebuild()


def _behaviour(
    node: SequenceNode | FallbackNode | RetryNode | RecoverNode | OptionNode | ConditionNode,
    provider: OptionProvider,
    log: list[TickRecord],
) -> py_trees.behaviour.Behaviour:
    if isinstance(node, OptionNode):
        return OptionBehaviour(node.option, provider, log)
    if isinstance(node, ConditionNode):
        return ConditionBehaviour(node.condition, provider, log)
    if isinstance(node, RetryNode):
        child = _behaviour(node.child, provider, log)
        return py_trees.decorators.Retry(name=node.retry, child=child, num_failures=node.attempts)
    if isinstance(node, RecoverNode):
        recovery = py_trees.decorators.SuccessIsFailure(
            name=f"{node.recover}: recovery", child=_behaviour(node.recovery, provider, log)
        )
        child = _behaviour(node.child, provider, log)
        return py_trees.composites.Selector(
            name=node.recover, memory=True, children=[child, recovery]
        )
    built = [_behaviour(c, provider, log) for c in node.children]
    if isinstance(node, SequenceNode):
        return py_trees.composites.Sequence(name=node.sequence, memory=True, children=built)
    return py_trees.composites.Selector(name=node.fallback, memory=True, children=built)


def _tree_error(issue: Issue) -> type[SkillsError]:
    """A bad node is a :class:`TreeSpecError`; the rest of the file a :class:`FileFormatError`."""
    node = (issue.path == "root" and issue.kind != "missing") or issue.path.startswith(
        ("root.", "root[")
    )
    return TreeSpecError if node else FileFormatError


def build_tree(
    spec: Mapping[str, Any], provider: OptionProvider, source: str = "<tree>"
) -> AssemblyTree:
    """Build a tree from its parsed definition (see the module documentation).

    Raises:
        FileFormatError: wrong ``kind`` or ``version``, or a missing ``name`` or ``root``.
        TreeSpecError: a malformed node.
    """
    tree = validate(TreeFile, spec, source, _tree_error)
    log: list[TickRecord] = []
    return AssemblyTree(tree.name, _behaviour(tree.root, provider, log), log)


def load_tree(path: str | os.PathLike[str], provider: OptionProvider) -> AssemblyTree:
    """Read and build a tree file.

    Raises:
        FileFormatError: unreadable YAML or a wrong kind/version; TreeSpecError: a bad node.
    """
    try:
        spec = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise FileFormatError(f"{path}: cannot read the tree ({exc})") from exc
    return build_tree(spec, provider, str(path))


def run_tree(tree: AssemblyTree, max_ticks: int = 100_000) -> TreeRun:
    """Tick ``tree`` until its root succeeds or fails, or ``max_ticks`` ticks have passed."""
    root = tree.root
    status = py_trees.common.Status.RUNNING
    ticks = 0
    while ticks < max_ticks:
        ticks += 1
        for leaf in root.iterate():
            if isinstance(leaf, OptionBehaviour | ConditionBehaviour):
                leaf.tick_count = ticks
        root.tick_once()
        status = root.status
        if status != py_trees.common.Status.RUNNING:
            break
    if status == py_trees.common.Status.SUCCESS:
        return TreeRun("success", ticks, "the tree succeeded", tuple(tree.log))
    if status == py_trees.common.Status.RUNNING:
        root.stop(py_trees.common.Status.INVALID)
        return TreeRun("failure", ticks, f"no result within {max_ticks} ticks", tuple(tree.log))
    last = tree.log[-1] if tree.log else None
    failures = [r for r in tree.log if r.status == "failure" and r.reason]
    if last is not None and last.status == "failure" and not last.reason:
        reason = f"the condition {last.leaf} does not hold"
    else:
        reason = failures[-1].reason if failures else "no leaf ran"
    return TreeRun("failure", ticks, reason, tuple(tree.log))


def write_dot(tree: AssemblyTree, path: str | os.PathLike[str]) -> list[Path]:
    """Write the tree as Graphviz DOT (``path``), and as PNG beside it where ``dot`` exists."""
    graph = py_trees.display.dot_tree(tree.root)
    target = Path(path)
    atomic_write_text(target, graph.to_string())
    written = [target]
    if shutil.which("dot"):
        png = target.with_suffix(".png")
        graph.write_png(str(png))
        written.append(png)
    return written
