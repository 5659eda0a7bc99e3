gains:
  w_force: 56.44310079489082
  w_force_rate_xy: 60.57802572231376
  w_force_rate_z: 10.715591451826924
  w_linear_momentum_xy: 36.36205829712841
  w_linear_momentum_z: 96.585732523438
  w_angular_momentum: 77.5218504328662
  w_contact_position: 96.32693297865288
  k_zmp: 0.7485628535641743
  k_com: 3.713868617454459
  k_foot_linear: 4.773300320586387
  k_foot_angular: 3.0731675909354332
  k_com_qp: 2.495695308671947
  k_torso_height: 3.7559036513874866
  k_torso_angular: 4.420515092212871
