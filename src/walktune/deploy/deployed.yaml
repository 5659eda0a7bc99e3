# The gains real robots run today, as facts read from the stacks' public config files (the commit of each), in
# walktune's gain names. Export warns for a value outside [smallest, largest] of these; the wide gain box
# (walktune.gains.WIDE_BOUNDS) is built from them. Stance values of walking-controllers' gain scheduling and
# simulation-only robots are listed under `also` and do not set the ranges.
sources:
  - robot: ergoCubSN001
    stack: blf-dnn-mpc
    source: ami-iit/paper_romualdi_viceconte_2024_humanoids_dnn-mpc-walking 50d8269, src/centroidal-mpc-walking/config/robots/ergoCubSN001
    gains:
      k_com: 4.0
      k_zmp: 0.8
      k_foot_linear: 10.0
      k_foot_angular: 4.0
      k_com_qp: 10.0
      k_torso_height: 5.0
      k_torso_angular: 5.0
      w_linear_momentum_xy: 10.0
      w_linear_momentum_z: 100.0
      w_contact_position: 60.0
      w_force_rate_xy: 0.1
      w_force_rate_z: 10.0
      w_angular_momentum: 500.0
      w_force: 10.0
  - robot: iCubGenova09
    stack: blf-centroidal-mpc
    source: ami-iit/paper_romualdi_2022_icra_centroidal-mpc-walking 0bed18c, src/centroidal-mpc-walking/config/robots/iCubGenova09
    gains:
      k_com: 5.0
      k_zmp: 1.0
      k_foot_linear: 5.0
      k_foot_angular: 4.0
      k_com_qp: 10.0
      k_torso_angular: 5.0
      w_linear_momentum_xy: 1.0
      w_linear_momentum_z: 200.0
      w_contact_position: 200.0
      w_force_rate_xy: 10.0
      w_force_rate_z: 10.0
      w_angular_momentum: 100.0
  - robot: ergoCubSN001
    stack: walking-controllers
    source: robotology/walking-controllers 7e76f51, src/WalkingModule/app/robots/ergoCubSN001/dcm_walking (joypad_control)
    gains:
      k_zmp: 1.3
      k_com: 5.0
      k_foot_linear: 7.0
      k_foot_angular: 5.0
      k_com_qp: 2.0
      k_torso_height: 1.0
      k_torso_angular: 5.0
    also:
      kZMP_stance: 0.1
      kCoM_stance: 4.0
  - robot: iCubGenova09
    stack: walking-controllers
    source: robotology/walking-controllers 7e76f51, src/WalkingModule/app/robots/iCubGenova09/dcm_walking (joypad_control)
    gains:
      k_zmp: 1.8
      k_com: 5.0
      k_foot_linear: 7.0
      k_foot_angular: 5.0
      k_com_qp: 2.0
      k_torso_height: 0.5
      k_torso_angular: 5.0
    also:
      kZMP_stance: 0.5
      kCoM_stance: 4.0
