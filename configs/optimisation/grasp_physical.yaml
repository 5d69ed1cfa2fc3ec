# Physical refinement of the recorded grasp DMP (python -m scripts.optimise_dmp <this file>):
# every sample is a grasp episode in the simulated work cell; acceleration of the simulated TCP
# path + deviation from the demonstration + grasp failure; PI-BB with the published σ = 1.
version: 1
kind: optimisation
robot: iiwa14
source:
  dmp: configs/dmps/iiwa14/grasp.npz
  demonstration: configs/demonstrations/iiwa14/grasp.npz
dims: [x, y, z, rx, ry, rz]
exploration:
  sigma: 1.0
  unit: forcing
  covariance: isotropic
updater:
  name: pibb
  eliteness: 10
  covariance: {mode: decay, decay: 0.9, min_sigma: 0.1}
samples_per_update: 10
updates: 10
mode: physical
dt: 0.01
seed: 0
costs:
  acceleration: 1.0
  deviation: {weight: 1000.0, metric: path}
  failure: 1.0
output: outputs/optimisation/grasp_physical
physical:
  workers: 2
  block_seed: 0
  pick_offset: 0.0
  report_episodes: 20
  report_pick_offset: 0.02
