# Shipped tuned gains 'icub-walk-0.2' (walktune evaluate icub-walk-0.2 --robot icub --trajectory walk-0.2).
# Found by: walktune tune --robot icub --trajectory walk-0.2 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 43, score 4.32417, walked 20.00/20 s (complete walk)
gains:
  w_force: 37.96104582405033
  w_force_rate_xy: 95.49427980548585
  w_force_rate_z: 33.22967426567523
  w_linear_momentum_xy: 17.118296888866666
  w_linear_momentum_z: 125.42256693277855
  w_angular_momentum: 50.4870719582704
  w_contact_position: 73.48505294482662
  k_zmp: 0.7880481100527209
  k_com: 4.232450828329213
  k_foot_linear: 2.927971029696886
  k_foot_angular: 4.5948641672029025
  k_com_qp: 3.3075554728907264
  k_torso_height: 4.3570544409664995
  k_torso_angular: 2.0064791064692598
