gains:
  w_force: 93.69926511293441
  w_force_rate_xy: 73.38344833608357
  w_force_rate_z: 31.90696229581817
  w_linear_momentum_xy: 42.79601194780214
  w_linear_momentum_z: 117.92132618220393
  w_angular_momentum: 71.68792631326392
  w_contact_position: 103.3811002265745
  k_zmp: 0.8018222417991772
  k_com: 3.687882511123643
  k_foot_linear: 3.0150911988619327
  k_foot_angular: 1.36595021376378
  k_com_qp: 1.2404504272231731
  k_torso_height: 4.02931069925058
  k_torso_angular: 5.551344689140528
