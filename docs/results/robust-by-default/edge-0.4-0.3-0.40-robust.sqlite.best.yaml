gains:
  w_force: 78.29578850556113
  w_force_rate_xy: 55.82534017375199
  w_force_rate_z: 16.796740462661614
  w_linear_momentum_xy: 40.57608880097101
  w_linear_momentum_z: 98.38725127418522
  w_angular_momentum: 92.01204424277094
  w_contact_position: 90.94889922327452
  k_zmp: 0.8505260076716612
  k_com: 3.5090112182145563
  k_foot_linear: 3.782841363253034
  k_foot_angular: 8.1136349426856
  k_com_qp: 1.7626979621141112
  k_torso_height: 3.253099779104976
  k_torso_angular: 6.593283167314727
