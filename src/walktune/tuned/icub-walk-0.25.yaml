# Shipped tuned gains 'icub-walk-0.25' (walktune evaluate icub-walk-0.25 --robot icub --trajectory walk-0.25).
# Found by: walktune tune --robot icub --trajectory walk-0.25 --budget 150 --workers 1 --seed 0
# (robust: 8 draws of the real robot's error model, starting at the default gains). Retuned when the QP gained
# joint position limits, under which the earlier nominal set walked 15 of 20 held-out draws. best: evaluation 132,
# score 8.82084 (all 8 study draws walked); held-out verdict 20/20, the default gains 20/20.
gains:
  w_force: 18.045278106511624
  w_force_rate_xy: 69.16806655654652
  w_force_rate_z: 29.722053932741574
  w_linear_momentum_xy: 44.856297839206576
  w_linear_momentum_z: 109.71368226620186
  w_angular_momentum: 26.28354884598652
  w_contact_position: 132.84807254357577
  k_zmp: 0.8697636620639875
  k_com: 4.264606176413771
  k_foot_linear: 2.6359938761585546
  k_foot_angular: 8.784620367427456
  k_com_qp: 1.726591753596399
  k_torso_height: 1.4262032941728058
  k_torso_angular: 1.0216682552365288
