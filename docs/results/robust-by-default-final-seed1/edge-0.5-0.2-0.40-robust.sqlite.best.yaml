gains:
  w_force: 77.76913620137003
  w_force_rate_xy: 79.49804654859791
  w_force_rate_z: 26.976123667282483
  w_linear_momentum_xy: 16.28444917048634
  w_linear_momentum_z: 93.40611229879737
  w_angular_momentum: 30.76743682133566
  w_contact_position: 57.81473228214836
  k_zmp: 0.8325145566216487
  k_com: 4.01926001100838
  k_foot_linear: 3.163998026495446
  k_foot_angular: 6.1206617824302585
  k_com_qp: 1.503578715586829
  k_torso_height: 3.54992016330196
  k_torso_angular: 6.120325983216019
