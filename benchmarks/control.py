"""Impedance-control benchmark: controller cost per step next to mj_step's, circle tracking,
unknown-payload sag, and the interaction-safety experiment.

Safety experiment: the TCP moves at 0.25 m/s along +y and meets an unexpected rigid obstacle, a
horizontal cylinder standing in for a person's forearm, 5 cm after the start; the path goes on
15 cm "through" it. Compared: Cartesian impedance at 500 N/m (with and without a 30 N wrench
limit) and the stiff joint PD position controller tracking the joint path that the impedance run
produced without the obstacle. Reported: the peak and the final (quasi-static) contact force
between robot and obstacle, from ``mj_contactForce``.

Usage::

    python -m benchmarks.control --json OUT.json [--quick]
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.control import (
    CartesianImpedanceController,
    ControlLoop,
    FilterFactors,
    GravityCompensation,
    JointImpedanceController,
    TorqueController,
    add_mujoco_payload,
    position_controller,
    with_payload,
)
from hybrid_env.robot import ARM_JOINTS, FINGER_JOINT, Robot
from hybrid_env.scene import HOME_Q, ROBOT_PREFIX, TABLE_TOP, Scene, build_scene
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

ROBOTS = ("iiwa14", "iiwa7")
SPEED = 0.25
"""TCP speed of the safety experiment (m/s)."""
FREE_TRAVEL = 0.05
"""Distance (m) the leading edge of the gripper travels before touching the obstacle."""
PATH_LENGTH = 0.20
"""Length (m) of the commanded path, so 0.15 m of it lies beyond the obstacle's surface."""
FOREARM_RADIUS = 0.04
"""Radius (m) of the cylinder standing in for a forearm."""
GRIPPER_HALF_WIDTH = 0.085
"""Half width (m) of the gripper's palm along its y axis (world +y at the home pose)."""
IMPACT_WINDOW = 50
"""Steps (ms) after the first touch over which the impact peak is taken."""
SAFETY_STIFFNESS = (500.0, 500.0, 500.0, 50.0, 50.0, 50.0)
WRENCH_LIMIT = (30.0, 30.0, 30.0, 5.0, 5.0, 5.0)


@dataclass
class ObstacleCell:
    """The arm on its base and a fixed obstacle, nothing else: the safety experiment's world.

    Attributes mirror :class:`hybrid_env.scene.Scene` where the control loop needs them.
    """

    model: mujoco.MjModel
    robot: Robot
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    arm_actuators: np.ndarray
    tcp_site: int
    finger_qpos: int
    robot_geoms: np.ndarray
    obstacle_geom: int

    def reset(self, data: mujoco.MjData) -> None:
        """Arm at home at rest, gripper closed."""
        mujoco.mj_resetData(self.model, data)
        data.qpos[self.arm_qpos] = HOME_Q
        finger = self.model.joint(ROBOT_PREFIX + FINGER_JOINT)
        data.qpos[self.finger_qpos] = self.model.jnt_range[finger.id, 0]
        mujoco.mj_forward(self.model, data)


def obstacle_cell(robot_name: str, obstacle: np.ndarray | None) -> ObstacleCell:
    """Build the safety experiment's world; ``obstacle`` is the forearm's centre (m) or None.

    The forearm is a cylinder along world x, its contacts stiff (``solref`` 5 ms, critically
    damped): a rigid stand-in for a limb that is not pushed away.
    """
    robot = Robot(robot_name, base_position=(0.0, 0.0, TABLE_TOP))
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    frame = spec.worldbody.add_frame(pos=[0.0, 0.0, TABLE_TOP])
    frame.attach_body(robot.spec().body("link0"), ROBOT_PREFIX, "")
    centre = np.array([5.0, 5.0, 5.0]) if obstacle is None else obstacle
    spec.worldbody.add_geom(
        name="forearm",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[FOREARM_RADIUS, 0.15, 0.0],
        pos=centre,
        quat=[math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0],
        solref=[0.005, 1.0],
    )
    model = spec.compile()
    joints = [model.joint(ROBOT_PREFIX + name) for name in ARM_JOINTS]
    root = model.body(ROBOT_PREFIX + "link0").id
    robot_bodies = np.flatnonzero(model.body_rootid == model.body_rootid[root])
    return ObstacleCell(
        model=model,
        robot=robot,
        arm_qpos=np.array([int(j.qposadr[0]) for j in joints]),
        arm_dof=np.array([int(j.dofadr[0]) for j in joints]),
        arm_actuators=np.array([model.actuator(f"{ROBOT_PREFIX}motor{i}").id for i in range(1, 8)]),
        tcp_site=model.site(ROBOT_PREFIX + "gripper/tcp").id,
        finger_qpos=int(model.joint(ROBOT_PREFIX + FINGER_JOINT).qposadr[0]),
        robot_geoms=np.flatnonzero(np.isin(model.geom_bodyid, robot_bodies)),
        obstacle_geom=model.geom("forearm").id,
    )


def contact_force(cell: ObstacleCell, data: mujoco.MjData) -> float:
    """Magnitude (N) of the total contact force between the robot and the obstacle."""
    total = np.zeros(3)
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        pair = {int(contact.geom1), int(contact.geom2)}
        if cell.obstacle_geom in pair and pair & set(cell.robot_geoms.tolist()):
            mujoco.mj_contactForce(cell.model, data, i, wrench)
            total += contact.frame.reshape(3, 3).T @ wrench[:3]
    return float(np.linalg.norm(total))


def impedance_controller(robot: Robot, wrench_limit: bool) -> CartesianImpedanceController:
    return CartesianImpedanceController(
        robot.model,
        robot.tcp_frame,
        stiffness=SAFETY_STIFFNESS,
        max_wrench=WRENCH_LIMIT if wrench_limit else math.inf,
    )


def safety_run(
    cell: ObstacleCell,
    controller: TorqueController,
    drive: Callable[[int], None],
    steps: int,
) -> dict[str, object]:
    """Run one approach; ``drive(k)`` sets the controller's reference before step ``k``."""
    data = mujoco.MjData(cell.model)
    cell.reset(data)
    loop = ControlLoop(cell, controller)
    loop.reset(data)
    forces = np.zeros(steps)
    qpos = np.zeros((steps + 1, 7))
    qvel = np.zeros((steps + 1, 7))
    qpos[0], qvel[0] = loop.state(data)
    for k in range(steps):
        drive(k)
        loop.apply(data)
        mujoco.mj_step(cell.model, data)
        forces[k] = contact_force(cell, data)
        qpos[k + 1], qvel[k + 1] = loop.state(data)
    touching = np.flatnonzero(forces > 0.0)
    dt = cell.model.opt.timestep
    first = int(touching[0]) if touching.size else steps
    return {
        "impact_peak_N": float(forces[first : first + IMPACT_WINDOW].max(initial=0.0)),
        "peak_force_N": float(forces.max()),
        "final_force_N": float(forces[-200:].mean()),
        "first_contact_s": first * dt if touching.size else None,
        "max_joint_speed_rad_s": float(np.abs(qvel).max()),
        "qpos": qpos,
        "qvel": qvel,
    }


def safety_experiment(robot_name: str) -> dict[str, dict[str, float | None]]:
    """Peak contact force: impedance (500 N/m, with and without wrench limit) vs stiff PD."""
    free = obstacle_cell(robot_name, None)
    data = mujoco.MjData(free.model)
    free.reset(data)
    start = data.site_xpos[free.tcp_site].copy()
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[free.tcp_site])
    obstacle = start + np.array([0.0, GRIPPER_HALF_WIDTH + FREE_TRAVEL + FOREARM_RADIUS, 0.075])
    cell = obstacle_cell(robot_name, obstacle)
    dt = free.model.opt.timestep
    moving = round(PATH_LENGTH / SPEED / dt)
    steps = moving + 800

    def cartesian_drive(controller: CartesianImpedanceController) -> Callable[[int], None]:
        def drive(k: int) -> None:
            s = min(k, moving) * dt * SPEED
            twist = np.array([0.0, SPEED if k < moving else 0.0, 0.0, 0.0, 0.0, 0.0])
            controller.set_reference(start + np.array([0.0, s, 0.0]), quat, twist)

        return drive

    results: dict[str, dict[str, float | None]] = {}
    nominal = impedance_controller(free.robot, wrench_limit=False)
    path = safety_run(free, nominal, cartesian_drive(nominal), steps)
    for name, limited in (("impedance_500", False), ("impedance_500_wrench_limit_30", True)):
        controller = impedance_controller(cell.robot, wrench_limit=limited)
        run = safety_run(cell, controller, cartesian_drive(controller), steps)
        results[name] = {k: v for k, v in run.items() if not k.startswith("q")}
    stiff = position_controller(cell.robot.model, HOME_Q, delta_tau_max=math.inf)
    q_path, qd_path = path["qpos"], path["qvel"]

    def joint_drive(k: int) -> None:
        stiff.set_reference(q_path[k + 1], qd_path[k + 1])

    run = safety_run(cell, stiff, joint_drive, steps)
    results["position_control"] = {k: v for k, v in run.items() if not k.startswith("q")}
    return results


def time_controllers(scene: Scene, steps: int) -> dict[str, object]:
    """Per-step cost (µs) of each controller and of mj_step on the same scene, same run."""
    robot = scene.robot
    controllers: dict[str, Callable[[], TorqueController]] = {
        "cartesian_inertia_dynamic": lambda: CartesianImpedanceController(
            robot.model, robot.tcp_frame
        ),
        "cartesian_unit_kinematic": lambda: CartesianImpedanceController(
            robot.model, robot.tcp_frame, damping="unit", nullspace_projector="kinematic"
        ),
        "joint_impedance": lambda: JointImpedanceController(robot.model, stiffness=200.0),
        "gravity_compensation": lambda: GravityCompensation(robot.model, damping=1.0),
    }
    result: dict[str, object] = {}
    step_times = []
    for name, make in controllers.items():
        data = mujoco.MjData(scene.model)
        scene.reset(data)
        controller = make()
        loop = ControlLoop(scene, controller)
        loop.reset(data)
        compute = np.zeros(steps)
        physics = np.zeros(steps)
        for k in range(steps):
            t0 = time.perf_counter()
            loop.apply(data)
            t1 = time.perf_counter()
            mujoco.mj_step(scene.model, data)
            t2 = time.perf_counter()
            compute[k], physics[k] = t1 - t0, t2 - t1
        step_times.append(np.median(physics))
        result[name] = float(np.median(compute) * 1e6)
    mj_step = float(np.median(step_times) * 1e6)
    return {
        "mj_step_us": mj_step,
        "controller_us": result,
        "ratio_to_mj_step": {name: us / mj_step for name, us in result.items()},
    }


def circle_tracking(scene: Scene, feedforward: bool) -> dict[str, float]:
    """RMS and max TCP error (mm) on a 10 cm circle at 0.2 m/s, K = 1000 N/m, second lap."""
    radius, speed = 0.1, 0.2
    omega = speed / radius
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    controller = CartesianImpedanceController(scene.robot.model, scene.robot.tcp_frame)
    loop = ControlLoop(scene, controller)
    loop.reset(data)
    centre = controller.current("position") - np.array([radius, 0.0, 0.0])
    quat = controller.current("quaternion")
    dt = scene.model.opt.timestep
    steps = round(2.0 * 2.0 * math.pi / omega / dt)
    error = np.zeros(steps)
    for k in range(steps):
        angle = omega * k * dt
        twist = speed * np.array([-math.sin(angle), math.cos(angle), 0.0, 0.0, 0.0, 0.0])
        controller.set_reference(
            centre + radius * np.array([math.cos(angle), math.sin(angle), 0.0]),
            quat,
            twist if feedforward else None,
        )
        loop.step(data)
        wanted = centre + radius * np.array(
            [math.cos(angle + omega * dt), math.sin(angle + omega * dt), 0.0]
        )
        error[k] = np.linalg.norm(data.site_xpos[scene.tcp_site] - wanted)
    lap = error[steps // 2 :]
    return {"rms_mm": float(np.sqrt(np.mean(lap**2)) * 1e3), "max_mm": float(lap.max() * 1e3)}


def payload_sag(robot_name: str, mass: float = 2.0) -> dict[str, float]:
    """Steady sag (mm) at 1000 N/m of a payload at the TCP, unknown and known to the controller."""
    scene = build_scene(robot=robot_name)
    add_mujoco_payload(
        scene.model,
        int(scene.model.site_bodyid[scene.tcp_site]),
        mass,
        scene.model.site_pos[scene.tcp_site],
    )
    known = with_payload(scene.robot.model, mass, [0.0, 0.0, 0.0], scene.robot.tcp_frame)
    sag = {}
    for name, model in (("unknown_mm", scene.robot.model), ("known_mm", known)):
        data = mujoco.MjData(scene.model)
        scene.reset(data)
        controller = CartesianImpedanceController(model, scene.robot.tcp_frame)
        loop = ControlLoop(scene, controller)
        loop.reset(data)
        loop.step(data, 2500)
        sag[name] = float(
            (controller.current("position")[2] - data.site_xpos[scene.tcp_site][2]) * 1e3
        )
    sag["expected_unknown_mm"] = mass * 9.81 / 1000.0 * 1e3
    return sag


def step_response(scene: Scene, damping: str) -> dict[str, float]:
    """5 cm step along world x at 1000 N/m, ζ = 1, reference filter off: settle, overshoot."""
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    controller = CartesianImpedanceController(
        scene.robot.model,
        scene.robot.tcp_frame,
        damping=damping,
        filters=FilterFactors(reference=1.0),
    )
    loop = ControlLoop(scene, controller)
    loop.reset(data)
    start = controller.current("position")
    goal = start + np.array([0.05, 0.0, 0.0])
    controller.set_reference(goal, controller.current("quaternion"))
    steps = 2000
    tcp = np.zeros((steps, 3))
    for k in range(steps):
        loop.step(data)
        tcp[k] = data.site_xpos[scene.tcp_site]
    outside = np.flatnonzero(np.linalg.norm(tcp - goal, axis=1) > 1e-3)
    dt = scene.model.opt.timestep
    return {
        "settle_1mm_s": float((outside[-1] + 1) * dt) if outside.size else 0.0,
        "overshoot_percent": float(max(0.0, (tcp[:, 0] - start[0]).max() - 0.05) / 0.05 * 100),
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Run the benchmark, print the figures and write the JSON file if asked; returns them."""
    parser = make_parser("benchmarks.control", __doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), help="write the figures to this JSON file"
    )
    parser.add_argument("--quick", action="store_true", help="iiwa14 only, shorter timing")
    args = parser.parse_args(argv)
    robots = ROBOTS[:1] if args.quick else ROBOTS
    timing_steps = 2000 if args.quick else 10_000
    report: dict[str, object] = {"version": 1, "quick": args.quick, "robots": {}}
    for name in robots:
        scene = build_scene(robot=name)
        figures = {
            "timing": time_controllers(scene, timing_steps),
            "step_response_x": {d: step_response(scene, d) for d in ("inertia", "unit")},
            "tracking": {
                "twist_feedforward": circle_tracking(scene, feedforward=True),
                "no_feedforward": circle_tracking(scene, feedforward=False),
            },
            "payload_sag_2kg_1000Npm": payload_sag(name),
            "safety": safety_experiment(name),
        }
        report["robots"][name] = figures
        print_figures(name, figures)
    if args.json:
        write_output(args.json, json.dumps(report, indent=2))
    return report


def print_figures(name: str, figures: dict) -> None:
    timing = figures["timing"]
    print(f"\n== {name} ==")
    print(f"{'controller':32s} {'µs/step':>9s} {'× mj_step':>10s}")
    print(f"{'mj_step':32s} {timing['mj_step_us']:9.1f} {1.0:10.2f}")
    for key, us in timing["controller_us"].items():
        print(f"{key:32s} {us:9.1f} {timing['ratio_to_mj_step'][key]:10.2f}")
    print("\nstep 5 cm along x, ζ = 1:")
    for key, step in figures["step_response_x"].items():
        print(
            f"  damping {key:8s} settle {step['settle_1mm_s']:.3f} s, "
            f"overshoot {step['overshoot_percent']:.1f} %"
        )
    print("\ncircle r = 10 cm at 0.2 m/s, K = 1000 N/m:")
    for key, track in figures["tracking"].items():
        print(f"  {key:18s} RMS {track['rms_mm']:.2f} mm, max {track['max_mm']:.2f} mm")
    sag = figures["payload_sag_2kg_1000Npm"]
    print(
        f"\n2 kg payload at 1000 N/m: sag {sag['unknown_mm']:.2f} mm unknown "
        f"(m g / K = {sag['expected_unknown_mm']:.2f} mm), {sag['known_mm']:.3f} mm known"
    )
    print(f"\nsafety: TCP at {SPEED} m/s meets a rigid forearm, path 15 cm beyond it")
    header = ("impact N", "peak N", "final N", "contact s")
    print(f"{'controller':32s}" + "".join(f" {h:>10s}" for h in header))
    for key, run in figures["safety"].items():
        contact = run["first_contact_s"]
        shown = f"{contact:10.3f}" if contact is not None else f"{'none':>10s}"
        print(
            f"{key:32s} {run['impact_peak_N']:10.1f} {run['peak_force_N']:10.1f} "
            f"{run['final_force_N']:10.1f} {shown}"
        )


if __name__ == "__main__":
    sys.exit(run_main(main))
