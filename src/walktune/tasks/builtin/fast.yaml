# A rung the hand-picked default gains do not walk: walk-0.4 (0.3 s swing, 0.1 s double support, 0.32 m
# strides, 0.392 m/s over the walking phase), nominal, 20 s. Measured on main b573e4f: the default gains
# fall at 3.5 s; 3 of 40 random gain vectors (Table I box) walk it 20 s; the shipped icub-walk-0.3
# walks it (0.394 m/s). Scored by `success` (1 complete walk + torque and CoM tracking, else the
# walked fraction), so a tune sees how far each fall got.
# Since toe-off became iCub's default (issue 17, docs/envelope/stride-ceiling.md) the default gains walk
# walk-0.4 20 s: the task stays as the benchmark it was (docs/results/fast/), but it no longer starts
# from gains that fall. A gait the defaults cannot walk under a real robot's errors is `walk-0.45`
# (the README's tour, robust by default).
name: fast
description: "walk-0.4 (0.39 m/s), nominal, 20 s: the flat-footed default gains fell at 3.5 s (with toe-off they walk it)"
trajectories: [walk-0.4]
duration_s: 20.0
perturb: none
trials: 0
seed: 0
objective: success
