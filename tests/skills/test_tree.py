"""Behaviour trees over options, with a fake robot: fallbacks, re-grasps, bounded failure."""

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from skills.errors import FileFormatError
from skills.options import OptionResult
from skills.tree import TreeSpecError, build_tree, load_tree, run_tree, write_dot

TREES = Path(__file__).resolve().parents[2] / "configs" / "trees"


@dataclass
class FakeOption:
    name: str
    world: "FakeWorld"
    ticks_left: int = 3

    def can_start(self) -> OptionResult:
        if self.name in self.world.unreachable:
            return OptionResult.failure(f"{self.name}: goal out of reach")
        return OptionResult.success("ok")

    def start(self) -> OptionResult:
        self.world.started.append(self.name)
        failures = self.world.fail_next.get(self.name, 0)
        if failures:
            self.world.fail_next[self.name] = failures - 1
            return OptionResult.failure(f"{self.name}: no path within the time-out")
        return OptionResult.running()

    def step(self) -> OptionResult:
        self.ticks_left -= 1
        if self.ticks_left > 0:
            return OptionResult.running()
        self.world.apply(self.name)
        return OptionResult.success(f"{self.name} done")

    def abort(self) -> None:
        self.world.aborted.append(self.name)


@dataclass
class FakeWorld:
    """A block that can be grasped, slip during transport, and be placed."""

    grasped: bool = False
    in_slot: bool = False
    gripper_closed: bool = False
    slips_during_transport: int = 0
    misses_slot: bool = False
    fail_next: dict[str, int] = field(default_factory=dict)
    unreachable: set[str] = field(default_factory=set)
    started: list[str] = field(default_factory=list)
    aborted: list[str] = field(default_factory=list)
    at: str = "home"

    def option(self, name: str) -> FakeOption:
        return FakeOption(name, self)

    def condition(self, name: str) -> bool:
        if name == "block_grasped":
            return self.grasped
        if name == "block_in_slot":
            return self.in_slot
        raise KeyError(name)

    def apply(self, name: str) -> None:
        if name == "gripper(close)":
            self.gripper_closed = True
            self.grasped = self.at == "block"
        elif name == "gripper(open)":
            self.gripper_closed = False
            if self.grasped and self.at == "slot":
                self.in_slot = not self.misses_slot
            self.grasped = False
        elif name == "fine(grasp)":
            self.at = "block"
        elif name == "fine(place)":
            self.at = "slot" if self.grasped else "nowhere"
        elif name == "retreat(up)":
            if not self.grasped:
                self.gripper_closed = False
            self.at = "above"
        elif name.startswith("reach("):
            self.at = name
            if name == "reach(assembly)" and self.grasped and self.slips_during_transport:
                self.slips_during_transport -= 1
                self.grasped = False


def test_the_hybrid_tree_assembles_in_the_published_order():
    world = FakeWorld()
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert run.success and world.in_slot
    assert world.started == [
        "gripper(open)",
        "reach(grasp)",
        "fine(grasp)",
        "gripper(close)",
        "move(up)",
        "reach(assembly)",
        "fine(place)",
        "gripper(open)",
        "retreat(up)",
    ]


def test_a_block_let_go_beside_its_slot_fails_the_tree_naming_the_condition():
    world = FakeWorld(misses_slot=True)
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert not run.success and run.reason == "the condition block_in_slot does not hold"
    assert world.started[-1] == "retreat(up)"


def test_a_failed_reach_is_replanned_by_its_fallback():
    world = FakeWorld(fail_next={"reach(grasp)": 1, "reach(assembly)": 1})
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert run.success
    assert world.started.count("reach(grasp)") == 2
    assert world.started.count("reach(assembly)") == 2
    failures = [r for r in run.log if r.status == "failure" and r.leaf.startswith("reach")]
    assert len(failures) == 2 and "no path" in failures[0].reason


def test_a_slipped_block_triggers_a_regrasp():
    world = FakeWorld(slips_during_transport=1)
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert run.success and world.in_slot
    assert world.started.count("fine(grasp)") == 2
    assert world.started.count("gripper(close)") == 2


def test_a_failed_grasp_retreats_and_grasps_again():
    world = FakeWorld(fail_next={"fine(grasp)": 1})
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert run.success and world.in_slot
    first = world.started.index("fine(grasp)")
    assert world.started[first + 1 : first + 4] == ["retreat(up)", "gripper(open)", "reach(grasp)"]
    assert world.started.count("fine(grasp)") == 2


def test_a_failed_place_retreats_with_the_block_and_places_again():
    world = FakeWorld(fail_next={"fine(place)": 1})
    run = run_tree(load_tree(TREES / "hybrid.yaml", world))
    assert run.success and world.in_slot
    first = world.started.index("fine(place)")
    assert world.started[first : first + 3] == ["fine(place)", "retreat(up)", "fine(place)"]


def test_grasps_and_places_that_keep_failing_end_early_with_their_reason():
    grasping = FakeWorld(fail_next={"fine(grasp)": 99})
    run = run_tree(load_tree(TREES / "hybrid.yaml", grasping), max_ticks=10_000)
    assert not run.success and "fine(grasp): no path" in run.reason and run.ticks < 200
    assert grasping.started.count("fine(grasp)") == 3
    assert grasping.started.count("retreat(up)") == 3
    placing = FakeWorld(fail_next={"fine(place)": 99})
    run = run_tree(load_tree(TREES / "hybrid.yaml", placing), max_ticks=10_000)
    assert not run.success and "fine(place): no path" in run.reason and run.ticks < 200
    assert placing.started.count("fine(place)") == 2 and placing.grasped


def test_a_recover_node_fails_after_its_recovery_even_when_the_recovery_succeeds():
    spec = {
        "kind": "behaviour_tree",
        "version": 1,
        "name": "x",
        "root": {
            "recover": "r",
            "child": {"option": "fine(place)"},
            "recovery": {"option": "retreat(up)"},
        },
    }
    world = FakeWorld(fail_next={"fine(place)": 1})
    run = run_tree(build_tree(spec, world))
    assert not run.success and world.started == ["fine(place)", "retreat(up)"]
    assert "fine(place): no path" in run.reason
    healthy = FakeWorld()
    assert run_tree(build_tree(spec, healthy)).success and healthy.started == ["fine(place)"]


def test_an_unreachable_configuration_fails_with_its_reason_and_never_hangs():
    world = FakeWorld(unreachable={"reach(grasp)"})
    run = run_tree(load_tree(TREES / "hybrid.yaml", world), max_ticks=10_000)
    assert not run.success
    assert "reach(grasp): goal out of reach" in run.reason
    assert run.ticks < 100


def test_a_tree_that_never_finishes_fails_at_the_tick_limit():
    class Forever(FakeWorld):
        def option(self, name):
            option = FakeOption(name, self, ticks_left=10**9)
            return option

    world = Forever()
    run = run_tree(load_tree(TREES / "hybrid.yaml", world), max_ticks=50)
    assert not run.success and run.ticks == 50 and "50 ticks" in run.reason
    assert world.aborted == ["gripper(open)"]


def test_planning_and_dmp_only_trees_load():
    for name in ("planning_only", "dmp_only"):
        tree = load_tree(TREES / f"{name}.yaml", FakeWorld())
        assert tree.name == name


@pytest.mark.parametrize(
    ("spec", "error", "message"),
    [
        (
            {"kind": "behaviour_tree", "version": 2, "name": "x", "root": {}},
            FileFormatError,
            "version",
        ),
        ({"kind": "tree", "version": 1, "name": "x", "root": {}}, FileFormatError, "kind"),
        (
            {"kind": "behaviour_tree", "version": 1, "name": "x", "root": {"loop": "a"}},
            TreeSpecError,
            "exactly one of",
        ),
        (
            {
                "kind": "behaviour_tree",
                "version": 1,
                "name": "x",
                "root": {"retry": "r", "attempts": 0, "child": {"option": "a"}},
            },
            TreeSpecError,
            "attempts",
        ),
        (
            {
                "kind": "behaviour_tree",
                "version": 1,
                "name": "x",
                "root": {"sequence": "s", "children": []},
            },
            TreeSpecError,
            "non-empty list",
        ),
        (
            {
                "kind": "behaviour_tree",
                "version": 1,
                "name": "x",
                "root": {"recover": "r", "child": {"option": "a"}},
            },
            TreeSpecError,
            "recovery",
        ),
    ],
)
def test_bad_tree_definitions_are_refused(spec, error, message):
    with pytest.raises(error, match=message):
        build_tree(spec, FakeWorld())


def test_trees_render_to_dot(tmp_path):
    tree = load_tree(TREES / "hybrid.yaml", FakeWorld())
    written = write_dot(tree, tmp_path / "hybrid.dot")
    text = written[0].read_text()
    assert text.startswith("digraph") and "reach(grasp)" in text and "fine(place)" in text
