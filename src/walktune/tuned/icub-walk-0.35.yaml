# Shipped tuned gains 'icub-walk-0.35' (walktune evaluate icub-walk-0.35 --robot icub --trajectory walk-0.35).
# Found by: walktune tune --robot icub --trajectory walk-0.35 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 36, score 4.14707, walked 20.00/20 s (complete walk)
gains:
  w_force: 25.690295101997876
  w_force_rate_xy: 100.08002084949071
  w_force_rate_z: 58.034528604825134
  w_linear_momentum_xy: 34.00217168361121
  w_linear_momentum_z: 126.84098076330446
  w_angular_momentum: 29.769317995592676
  w_contact_position: 119.63888881908747
  k_zmp: 0.6367983093299885
  k_com: 4.2614058551830745
  k_foot_linear: 3.0474912272436283
  k_foot_angular: 7.198853356052545
  k_com_qp: 1.701246911533025
  k_torso_height: 3.838318501071895
  k_torso_angular: 5.2068068525276985
