# best of cmaes-success-run02.sqlite (evaluation 15, K-trial score 10.8145) in docs/results/fast-robust
k_com: 3.705543377454994
k_com_qp: 3.1424083007731625
k_foot_angular: 4.022352121127303
k_foot_linear: 2.548441794430523
k_torso_angular: 5.475004931797043
k_torso_height: 2.446805571962355
k_zmp: 0.8644270959350485
w_angular_momentum: 71.25003788946108
w_contact_position: 149.3000499585835
w_force: 86.56897744270177
w_force_rate_xy: 103.41746737257849
w_force_rate_z: 11.860523805557573
w_linear_momentum_xy: 49.84841937951173
w_linear_momentum_z: 118.34375842078902
