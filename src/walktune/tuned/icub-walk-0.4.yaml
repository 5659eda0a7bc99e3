# Shipped tuned gains 'icub-walk-0.4' (walktune evaluate icub-walk-0.4 --robot icub --trajectory walk-0.4): the fast task's best.
# Found by: walktune campaign --task fast --algos ga,cmaes,de,es,random,cma-ipop --objectives success --out-dir docs/results/fast
# (laptop preset: 5 runs x 40 walks, popsize 10); the best of its 30 studies: cmaes-success-run00, evaluation 29, success score 1.8054 (complete walk).
gains:
  k_com: 4.309937916702517
  k_com_qp: 4.445518634953296
  k_foot_angular: 4.423007097403298
  k_foot_linear: 3.399430971952831
  k_torso_angular: 6.825554695416271
  k_torso_height: 4.470493737399686
  k_zmp: 0.7615944939479216
  w_angular_momentum: 94.50061675693809
  w_contact_position: 32.2148029092905
  w_force: 26.917084593073852
  w_force_rate_xy: 93.6619167916429
  w_force_rate_z: 12.634687446200804
  w_linear_momentum_xy: 40.971017975489595
  w_linear_momentum_z: 126.50879599059482
