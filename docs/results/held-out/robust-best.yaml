# best of ga-success-run00.sqlite (evaluation 10, K-trial score 6.7633) in docs/results/robust
k_com: 4.4615959884583205
k_com_qp: 4.3890353146873355
k_foot_angular: 4.283402452671066
k_foot_linear: 4.0762120195706935
k_torso_angular: 5.140781572501924
k_torso_height: 1.1520995150144189
k_zmp: 0.8960563185592985
w_angular_momentum: 140.83996999096502
w_contact_position: 14.248677325887538
w_force: 41.8774851622211
w_force_rate_xy: 139.05041001871896
w_force_rate_z: 78.55580642408844
w_linear_momentum_xy: 49.07433296639405
w_linear_momentum_z: 115.76739855802424
