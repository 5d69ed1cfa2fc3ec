# Kinematic refinement of the recorded grasp DMP (python -m scripts.optimise_dmp <this file>):
# batched open-loop rollouts, acceleration + deviation from the demonstration, PI-BB, σ = 1.
# `--explore 1,20` draws the published Fig. C.2 (exploration with σ = 1 and σ = 20).
version: 1
kind: optimisation
robot: iiwa14
source:
  dmp: configs/dmps/iiwa14/grasp.npz
  demonstration: configs/demonstrations/iiwa14/grasp.npz
exploration:
  sigma: 1.0
  unit: forcing
updater:
  name: pibb
  eliteness: 10
  covariance: {mode: decay, decay: 0.9, min_sigma: 0.1}
samples_per_update: 10
updates: 40
mode: kinematic
dt: 0.01
seed: 0
costs:
  acceleration: 1.0
  deviation: {weight: 1000.0, metric: path}
output: outputs/optimisation/grasp_kinematic
