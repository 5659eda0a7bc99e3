gains:
  w_force: 44.6350093849322
  w_force_rate_xy: 65.42649107962848
  w_force_rate_z: 15.93970388624038
  w_linear_momentum_xy: 29.077742314578074
  w_linear_momentum_z: 89.68695805744343
  w_angular_momentum: 60.78779643485777
  w_contact_position: 95.45722822736754
  k_zmp: 0.8932577910897942
  k_com: 3.845822976757118
  k_foot_linear: 3.409459119765375
  k_foot_angular: 5.132151863653311
  k_com_qp: 2.946264086025518
  k_torso_height: 2.8720552919271034
  k_torso_angular: 5.499746031392853
