# Planning only: plan to the perceived block and slot poses (IK; with position-only perception
# the orientation is left to the planner's default), approach in a straight line, grasp, place.
version: 1
kind: behaviour_tree
name: planning_only
root:
  sequence: assemble
  children:
    - option: gripper(open)
    - option: reach_pose(block)
    - option: approach(block)
    - option: gripper(close)
    - option: move(up)
    - condition: block_grasped
    - option: reach_pose(slot)
    - option: approach(slot)
    - option: gripper(open)
    - option: move(up)
    - condition: block_in_slot
