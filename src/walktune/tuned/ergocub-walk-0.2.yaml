# Shipped tuned gains 'ergocub-walk-0.2' (walktune evaluate ergocub-walk-0.2 --robot ergocub --trajectory walk-0.2).
# Found by: walktune tune --robot ergocub --robot-model PATH/TO/ergoCub --trajectory walk-0.2 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 14, score 3.55189, walked 20.00/20 s (complete walk)
gains:
  w_force: 135.4449134856334
  w_force_rate_xy: 129.89889084417126
  w_force_rate_z: 120.4241068861068
  w_linear_momentum_xy: 16.188804737476385
  w_linear_momentum_z: 111.04100674241289
  w_angular_momentum: 37.301666840368156
  w_contact_position: 116.7812539065626
  k_zmp: 0.773135680998542
  k_com: 4.14716289256083
  k_foot_linear: 2.9780732614711587
  k_foot_angular: 3.4951941149466523
  k_com_qp: 1.3703126637316698
  k_torso_height: 2.863504168180561
  k_torso_angular: 1.6579520532018643
