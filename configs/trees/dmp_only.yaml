# DMP only: one DMP learnt from a demonstration of the whole assembly motion, from the start
# pose to the placement, opening and closing the gripper when the demonstration did.
version: 1
kind: behaviour_tree
name: dmp_only
root:
  sequence: assemble
  children:
    - option: fine(assembly)
    - option: gripper(open)
    - option: move(up)
    - condition: block_in_slot
