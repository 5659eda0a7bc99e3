# The paper's experiment: its slow forward walk (1 s swing, 1 s double support, 0.10 m strides), 20 s,
# nominal (no perturbation: the simulator is deterministic, one walk says everything), scored by G2 as
# the paper's Fig. 4 (G1 with --objective g1). `walktune tune --task paper` is `walktune tune`: the same
# settings, the same points, the same scores. Every gain vector in the Table I box walks it (100 of
# 100 random ones, docs/envelope/census.md): G1 ties at 500 and G2 separates walks by about 0.1 %.
name: paper
description: "the paper's forward walk, nominal, 20 s (G2 as in the paper)"
trajectories: [forward]
duration_s: 20.0
perturb: none
trials: 0
seed: 0
objective: g2
