# Shipped tuned gains 'icub-turn-0.1' (walktune evaluate icub-turn-0.1 --robot icub --trajectory turn-0.1).
# Found by: walktune tune --robot icub --trajectory turn-0.1 --algo cma-ipop --objective g2 --budget 44 --popsize 11 --seed 0
# (starts at the Table I box centre, not at the default gains). best: evaluation 25, score 4.39818, walked 20.00/20 s (complete walk)
gains:
  w_force: 126.3287235198013
  w_force_rate_xy: 29.28266421141189
  w_force_rate_z: 16.295583628527208
  w_linear_momentum_xy: 20.627769581375016
  w_linear_momentum_z: 132.76378057772203
  w_angular_momentum: 93.0743105182688
  w_contact_position: 57.705219681413304
  k_zmp: 0.9662906281314846
  k_com: 4.2304102905519345
  k_foot_linear: 3.781267165346933
  k_foot_angular: 1.3847385253634865
  k_com_qp: 1.8890383161363669
  k_torso_height: 3.8485796499365406
  k_torso_angular: 1.3585651673972552
