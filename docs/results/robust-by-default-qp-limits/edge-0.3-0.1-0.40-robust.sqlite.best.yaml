gains:
  w_force: 47.49617840110535
  w_force_rate_xy: 98.7183198392929
  w_force_rate_z: 49.88352477159928
  w_linear_momentum_xy: 36.24739042443116
  w_linear_momentum_z: 93.53609378221222
  w_angular_momentum: 62.38424115670573
  w_contact_position: 95.74354074182418
  k_zmp: 0.9774709115678136
  k_com: 4.1043741038596355
  k_foot_linear: 3.0055166650519896
  k_foot_angular: 4.00720301550118
  k_com_qp: 2.7738216718946003
  k_torso_height: 4.078266355598219
  k_torso_angular: 7.179377567197155
