# Option library of the iiwa7: stored configurations, fine skills (DMPs learnt from the recorded
# demonstrations) and planner settings. Paths are relative to this file.
version: 1
kind: option_library
robot: iiwa7
configurations: ../configurations/iiwa7.yaml
planner: {planner: RRTConnect, planning_margin: 0.015, time_limit: 2.0}
tick: 0.02
# The block that the configurations and demonstrations were made with; grasp and assembly are
# turned about the tool axis for other blocks (see hybrid_env/options/configurations.py).
reference_block: {block_seed: 0, block: 0, configurations: [grasp, assembly]}
fine:
  grasp: {dmp: ../dmps/iiwa7/grasp.npz, target: block, align: true}
  place: {dmp: ../dmps/iiwa7/place.npz, target: slot, align: true}
  assembly:
    dmp: ../dmps/iiwa7/assembly.npz
    target: slot
    demonstration: ../demonstrations/iiwa7/assembly.npz
