# Physical refinement of the synthetic stand-in grasp (python -m scripts.optimise_dmp <this file>):
# a 10 cm, 1 s minimum-jerk approach straight down from the TCP of the `grasp` configuration,
# fitted with 15 basis functions; otherwise as grasp_physical.yaml.
version: 1
kind: optimisation
robot: iiwa14
source:
  synthetic_grasp: {duration: 1.0, depth: 0.1}
  n_basis: 15
exploration:
  sigma: 1.0
  unit: forcing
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
output: outputs/optimisation/grasp_physical_synthetic
physical:
  workers: 2
  report_episodes: 20
  report_pick_offset: 0.02
