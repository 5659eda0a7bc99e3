gains:
  w_force: 95.6550543037409
  w_force_rate_xy: 27.36204656385808
  w_force_rate_z: 116.3341340828664
  w_linear_momentum_xy: 8.545049172041132
  w_linear_momentum_z: 104.51760720499388
  w_angular_momentum: 142.1316508236264
  w_contact_position: 128.7516858267611
  k_zmp: 0.9712929248634901
  k_com: 4.198234512226303
  k_foot_linear: 4.407484103188415
  k_foot_angular: 7.775381759323716
  k_com_qp: 4.489535936825891
  k_torso_height: 4.893111976515723
  k_torso_angular: 1.3608201217705154
