# The assembly tree of the published system (thesis Fig. 3), with fallbacks and recoveries:
# reach(grasp) -> fine(grasp) -> close -> reach(assembly) -> fine(place) -> open -> retreat.
# A failed reach is re-planned (retry); a block that slipped (seen from its pose) is grasped again.
# A failed grasp (e.g. a finger that landed on the block) opens the hand and retreats straight up
# before the next attempt re-plans, re-perceives and grasps again (at most 3 attempts); a failed
# place retreats straight up with the block and places again (at most 2 attempts). Once the
# attempts are used up the tree fails with the reason of the last failure.
version: 1
kind: behaviour_tree
name: hybrid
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
              - recover: grasp
                child:
                  sequence: grasp_block
                  children:
                    - option: gripper(open)
                    - retry: replan_grasp
                      attempts: 2
                      child: {option: reach(grasp)}
                    - option: fine(grasp)
                    - option: gripper(close)
                    - option: move(up)
                    - condition: block_grasped
                recovery: {option: retreat(up)}
          - retry: replan_assembly
            attempts: 2
            child: {option: reach(assembly)}
          - condition: block_grasped
    - retry: replace
      attempts: 2
      child:
        recover: place
        child: {option: fine(place)}
        recovery: {option: retreat(up)}
    - option: gripper(open)
    - option: retreat(up)
    - condition: block_in_slot
