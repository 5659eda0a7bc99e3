"""ergoCub's dnn-mpc-walking app (the paper's kind of architecture: centroidal MPC -> CoM-ZMP -> QP IK).

Layout read from ami-iit/paper_romualdi_viceconte_2024_humanoids_dnn-mpc-walking at 50d8269, robots/ergoCubSN001:
``dnn-mpc-walking.ini`` holds the CoM-ZMP gains; ``dnn-mpc/ik.ini`` the IK tasks, whose group names are those of
its ``tasks (...)`` list (LEFT_FOOT, RIGHT_FOOT: SE3Task; COM: CoMTask, mask x y; CHEST: SO3Task; ROOT_TASK: R3Task,
mask z); ``dnn-mpc/centroidal_mpc.ini`` (included as TRAJECTORY_ADJUSTMENT/CENTROIDAL_MPC) the MPC weights at its
top level. The app builds on BLF 0.17 or later (its CMake asks for 0.17, its environment pins 0.19.0); its MPC is a
fork of BLF's that reads BLF's weight keys plus ``force_weight``.
"""

from __future__ import annotations

from walktune.deploy.stack import GainKey, StackFormat, released

MAIN = "dnn-mpc-walking.ini"
IK = "dnn-mpc/ik.ini"
MPC = "dnn-mpc/centroidal_mpc.ini"

KEYS = (
    GainKey(MAIN, "COM_ZMP_CONTROLLER", "com_gain", ("k_com", "k_com")),
    GainKey(MAIN, "COM_ZMP_CONTROLLER", "zmp_gain", ("k_zmp", "k_zmp")),
    GainKey(IK, "LEFT_FOOT", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "LEFT_FOOT", "kp_angular", ("k_foot_angular",)),
    GainKey(IK, "RIGHT_FOOT", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "RIGHT_FOOT", "kp_angular", ("k_foot_angular",)),
    GainKey(IK, "COM", "kp_linear", ("k_com_qp",)),
    GainKey(IK, "CHEST", "kp_angular", ("k_torso_angular",)),
    GainKey(IK, "ROOT_TASK", "kp_linear", ("k_torso_height",)),
    GainKey(MPC, "", "com_weight", ("w_linear_momentum_xy", "w_linear_momentum_xy", "w_linear_momentum_z")),
    GainKey(MPC, "", "contact_position_weight", ("w_contact_position",)),
    GainKey(MPC, "", "force_rate_of_change_weight", ("w_force_rate_xy", "w_force_rate_xy", "w_force_rate_z")),
    GainKey(MPC, "", "angular_momentum_weight", ("w_angular_momentum",)),
    GainKey(MPC, "", "contact_force_symmetry_weight", ("w_force",)),
)

FORMAT = StackFormat(
    name="blf-dnn-mpc",
    stack="ami-iit/paper_romualdi_viceconte_2024_humanoids_dnn-mpc-walking 50d8269",
    robots="ergoCubSN001, ergoCubGazeboV1_1",
    versions=released("0.17.0"),
    default_version="0.19.0",
    table=lambda version: KEYS,
    missing=lambda version: {},
    notes=("the IK group names are those of ik.ini's `tasks (...)` list in the app as read; a robot that names its "
           "tasks otherwise needs its own names",
           "force_weight (the fork's force regularisation) has no walktune gain and is not written"),
)
