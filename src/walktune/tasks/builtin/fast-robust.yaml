# The `fast` rung (walk-0.4, 0.39 m/s) under 30 N chest pushes (0.1 s, random phase and direction), K = 8
# trials drawn with common random numbers. walk-0.4 sits on iCub's edge: measured on main b573e4f (trial
# seeds trial_seed(0, j, ROBUST_STREAM), j < 8), the shipped icub-walk-0.3 walks 8/8 nominal, push=20 5/8,
# push=30 5/8, but only 0-2/8 under any model or sensing error (mass=0.05 2/8, friction=0.2 2/8,
# latency=0.01 0/8, noise=0.002 1/8; mass=0.1,friction=0.2,latency=0.01,noise=0.002 1/8), so the milder
# set is pushes alone (icub-walk-0.3 over task seeds 0-3: 5, 6, 5, 6 of 8). The default gains fall at
# 3.5 s on every trial (0/8, nominal 0/8).
name: fast-robust
description: "walk-0.4 (0.39 m/s) under 30 N chest pushes, 8 trials: the default gains fall at 3.5 s"
trajectories: [walk-0.4]
duration_s: 20.0
perturb: push=30
trials: 8
seed: 0
objective: success
