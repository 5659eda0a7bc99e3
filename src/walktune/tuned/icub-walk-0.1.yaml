# Shipped tuned gains 'icub-walk-0.1' (walktune evaluate icub-walk-0.1 --robot icub --trajectory walk-0.1).
# Found by: walktune tune --robot icub --trajectory walk-0.1 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 35, score 4.40836, walked 20.00/20 s (complete walk)
gains:
  w_force: 149.79005379718078
  w_force_rate_xy: 68.61983926165965
  w_force_rate_z: 60.31266452011516
  w_linear_momentum_xy: 45.463500753531
  w_linear_momentum_z: 128.46833622393177
  w_angular_momentum: 118.07768517625892
  w_contact_position: 39.66380615677642
  k_zmp: 0.8557506172822602
  k_com: 4.618919923196891
  k_foot_linear: 3.8176761045709817
  k_foot_angular: 4.302122754024545
  k_com_qp: 2.3664188181114127
  k_torso_height: 2.7039894336249666
  k_torso_angular: 1.9753857548071294
