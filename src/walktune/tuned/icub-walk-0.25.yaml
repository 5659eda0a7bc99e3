# Shipped tuned gains 'icub-walk-0.25' (walktune evaluate icub-walk-0.25 --robot icub --trajectory walk-0.25).
# Found by: walktune tune --robot icub --trajectory walk-0.25 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 37, score 4.27817, walked 20.00/20 s (complete walk)
gains:
  w_force: 51.860243617060654
  w_force_rate_xy: 105.96698051037535
  w_force_rate_z: 29.184430183332566
  w_linear_momentum_xy: 39.74748465749476
  w_linear_momentum_z: 106.56938040729652
  w_angular_momentum: 59.642946603728504
  w_contact_position: 119.6290861180654
  k_zmp: 0.6164965986421771
  k_com: 3.9862091477910373
  k_foot_linear: 3.135649063625973
  k_foot_angular: 7.263001927465492
  k_com_qp: 3.553179886617838
  k_torso_height: 1.7764370565300367
  k_torso_angular: 4.220776861005166
