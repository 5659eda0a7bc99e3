# The paper's forward walk under the errors a real robot brings and a chest push, K = 10 trials drawn
# with common random numbers (every gain vector meets the same 10 draws; validate draws others).
# Measured on the default gains (main b573e4f, trial seeds trial_seed(0, j, ROBUST_STREAM), j < 20):
#   push=90: 15/20, push=100: 10/20, push=110: 4/20, push=120: 3/20 (0.1 s on the chest, random phase
#   and direction); mass=0.1,friction=0.3,latency=0.02,noise=0.005 with push=90: 14/20, push=100: 9/20.
# This spec, first 10 draws: 5/10 walk 20 s (the others fall at 5.1-12.3 s), so the defaults score 5
# trials of 10 and a tune has room on both sides; over task seeds 0-4 (50 draws) 19/50 (38 %), 5/4/1/6/3
# per seed: a fixed gain vector's score moves by about +-2 trials between draws (README, Tasks). Scored by
# `success`.
name: robust
description: "the paper's forward walk under model errors, latency, noise and a 100 N push, 10 trials"
trajectories: [forward]
duration_s: 20.0
perturb: mass=0.1,friction=0.3,latency=0.02,noise=0.005,push=100
trials: 10
seed: 0
objective: success
