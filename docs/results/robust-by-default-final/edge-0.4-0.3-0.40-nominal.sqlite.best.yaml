gains:
  w_force: 94.09116761294676
  w_force_rate_xy: 86.77805413762076
  w_force_rate_z: 37.02129599385234
  w_linear_momentum_xy: 38.31022185849824
  w_linear_momentum_z: 95.65481152640822
  w_angular_momentum: 76.11738999362585
  w_contact_position: 97.57477681358289
  k_zmp: 0.752477278705504
  k_com: 3.691324672981889
  k_foot_linear: 4.88387071748589
  k_foot_angular: 2.639861102324807
  k_com_qp: 2.591412296681818
  k_torso_height: 4.563689043568996
  k_torso_angular: 3.86071757108497
