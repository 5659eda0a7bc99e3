# Shipped tuned gains 'icub-walk-0.3' (walktune evaluate icub-walk-0.3 --robot icub --trajectory walk-0.3).
# Found by: walktune tune --robot icub --trajectory walk-0.3 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 30, score 4.20588, walked 20.00/20 s (complete walk)
gains:
  w_force: 100.41878429651543
  w_force_rate_xy: 74.80419968467456
  w_force_rate_z: 26.518836473887642
  w_linear_momentum_xy: 31.121580187156425
  w_linear_momentum_z: 118.70252364635655
  w_angular_momentum: 41.35599385568537
  w_contact_position: 79.61605158294076
  k_zmp: 0.7842236394641355
  k_com: 4.2125450862744644
  k_foot_linear: 3.9583002459000793
  k_foot_angular: 6.7779359716809555
  k_com_qp: 3.5354898720918397
  k_torso_height: 4.006743598914597
  k_torso_angular: 4.416439482459336
