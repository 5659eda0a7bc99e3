# The walk-0.3 rung (0.315 m/s) under 1 cm of CoM measurement noise (with the velocity and force noise
# that come with it, simulation/perturbations.py), K = 10 trials drawn with common random numbers. Chosen
# where the gains decide the outcome. Measured on main b573e4f/0e8fd9b, trial seeds
# trial_seed(0, j, ROBUST_STREAM), j < 8: default gains 4/8 (5/10 over the task's 10 draws), random:1 5/8, icub-walk-0.3 3/8,
# icub-walk-0.25 1/8, icub-walk-0.35 1/8, random:8 1/8; validation draws (seed 7, 12 trials): default
# 9/12. A cma-ipop tune (40 vectors, popsize 10) found a vector that walks all 8 of its draws.
# By contrast, on the paper's slow walk the failures under pushes and noise are set by the draw, not the
# gains (see robust.yaml), and walk-0.4 falls for the shipped icub-walk-0.3 under any model or sensing
# error (mass=0.05 2/8, friction=0.2 2/8, latency=0.01 0/8, noise=0.002 1/8; pushes of 20-30 N 5/8).
name: fast-robust
description: "walk-0.3 (0.31 m/s) under 1 cm CoM measurement noise, 10 trials: the default gains walk about half"
trajectories: [walk-0.3]
duration_s: 20.0
perturb: noise=0.01
trials: 10
seed: 0
objective: success
