# The default safety configuration (hybrid_env.safety): monitors of the real iiwa's safety
# controller (KUKA Sunrise.OS terms) with thresholds near the datasheet limits that the MJCF
# holds (position, speed, torque) and above what a nominal assembly episode reaches.
# Units: rad, rad/s, rad/s^2, m/s, N*m, N, s.
kind: safety
version: 1
profile: default
axis_range:            # stop before a joint would brake past its position limit minus margin
  margin: 0.01
  reaction: stop1
axis_velocity:         # stop when a joint's speed, 2 ms ahead, reaches 90 % of its limit
  fraction: 0.9
  lookahead: 0.002
  reaction: stop1
cartesian_velocity:    # TCP speed limit (our choice: above every skill's TCP speed; fifty planned
  tcp_speed: 2.0       # random reaches reach 1.3 m/s (iiwa 14) and 1.62 m/s (iiwa 7))
  reaction: stop1
axis_torque:           # a joint torque at its limit for longer than 0.5 s
  fraction: 1.0
  duration: 0.5
  reaction: stop1
collision:             # external joint torques from the momentum observer (10 ms time constant)
  observer_gain: 100.0
  joint_torque: [15.0, 15.0, 12.0, 12.0, 6.0, 4.0, 4.0]   # ~3x a nominal episode's peaks
  tcp_force: null
  reaction: stop1
stops:
  deceleration: 10.0   # STOP 1: joint deceleration along the path
  stop1_frequency: 60.0
  stop0_frequency: 200.0
