# The hybrid as published (thesis Fig. 3), before contact sensing and recovery: the fine skills run
# as plain DMPs (the strategy switches the option library's contact sensing off), a failed grasp
# or place fails the tree with its reason. Beside it, configs/trees/hybrid.yaml is the robust
# hybrid: the same options, contact sensing, re-grasp and re-place.
# reach(grasp) -> fine(grasp) -> close -> reach(assembly) -> fine(place) -> open -> retreat.
# A failed reach is re-planned (retry); a block that slipped (seen from its pose) is grasped again.
version: 1
kind: behaviour_tree
name: hybrid_published
root:
  sequence: assemble
  children:
    - retry: transport
      attempts: 3
      child:
        sequence: grasp_and_transport
        children:
          - fallback: hold_block
            children:
              - condition: block_grasped
              - sequence: grasp
                children:
                  - option: gripper(open)
                  - retry: replan_grasp
                    attempts: 2
                    child: {option: reach(grasp)}
                  - option: fine(grasp)
                  - option: gripper(close)
                  - option: move(up)
                  - condition: block_grasped
          - retry: replan_assembly
            attempts: 2
            child: {option: reach(assembly)}
          - condition: block_grasped
    - option: fine(place)
    - option: gripper(open)
    - option: move(up)
    - condition: block_in_slot
