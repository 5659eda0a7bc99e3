gains:
  w_force: 90.53907444111746
  w_force_rate_xy: 66.38693735578843
  w_force_rate_z: 14.369052241008598
  w_linear_momentum_xy: 23.50952453277101
  w_linear_momentum_z: 99.66042363067666
  w_angular_momentum: 72.25937894027297
  w_contact_position: 126.66077802642384
  k_zmp: 0.8475430575665623
  k_com: 3.674344910004572
  k_foot_linear: 3.63900615639664
  k_foot_angular: 4.293093187795261
  k_com_qp: 1.1496653012899238
  k_torso_height: 4.039088180699466
  k_torso_angular: 7.21731308543885
