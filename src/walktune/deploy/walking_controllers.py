"""robotology/walking-controllers: DCM planner -> ZMP-CoM -> QP IK (BLF's IK), no centroidal MPC.

Layout read from robotology/walking-controllers at 7e76f51, robots/ergoCubSN001 and iCubGenova09 (the
joypad_control mode; autonomous and iFeel_joint_retargeting have the same files): ``dcm_walking/common/
zmpControllerParams.ini`` (kZMP/kCoM, a walking and a stance value each, scheduled when useGainScheduling is on),
``dcm_walking/joypad_control/qpInverseKinematicsBlf.ini`` (COM_TASK, ROOT_TASK, LEFT_FOOT_TASK, RIGHT_FOOT_TASK) and
its ``tasks/torso.ini`` (included as TORSO_TASK). Only 7 of walktune's 14 gains exist here: the MPC weights do not.
walktune's ZMP-CoM law has one gain pair: it is written as both the walking and the stance values (the scheduling
then changes nothing); import reads the walking values and reports stance values that differ.
"""

from __future__ import annotations

from walktune.deploy.stack import GainKey, StackFormat, released

ZMP = "dcm_walking/common/zmpControllerParams.ini"
IK = "dcm_walking/joypad_control/qpInverseKinematicsBlf.ini"
TORSO = "dcm_walking/joypad_control/tasks/torso.ini"

KEYS = (
    GainKey(ZMP, "", "kZMP_walking", ("k_zmp",)),
    GainKey(ZMP, "", "kCoM_walking", ("k_com",)),
    GainKey(ZMP, "", "kZMP_stance", ("k_zmp",), primary=False),
    GainKey(ZMP, "", "kCoM_stance", ("k_com",), primary=False),
    GainKey(IK, "COM_TASK", "kp_linear", ("k_com_qp",)),
    GainKey(IK, "ROOT_TASK", "kp_linear", ("k_torso_height",)),
    GainKey(IK, "LEFT_FOOT_TASK", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "LEFT_FOOT_TASK", "kp_angular", ("k_foot_angular",)),
    GainKey(IK, "RIGHT_FOOT_TASK", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "RIGHT_FOOT_TASK", "kp_angular", ("k_foot_angular",)),
    GainKey(TORSO, "", "kp_angular", ("k_torso_angular",)),
)
_NO_MPC = "walking-controllers has no centroidal MPC"

FORMAT = StackFormat(
    name="walking-controllers",
    stack="robotology/walking-controllers 7e76f51",
    robots="ergoCubSN000-002, iCubGenova04/09 and their Gazebo models",
    versions=released("0.14.0"),
    default_version="0.19.0",
    table=lambda version: KEYS,
    missing=lambda version: {name: _NO_MPC for name in (
        "w_force", "w_force_rate_xy", "w_force_rate_z", "w_linear_momentum_xy", "w_linear_momentum_z",
        "w_angular_momentum", "w_contact_position")},
    notes=("the QP IK's keys are BLF's IK task keys (kp_linear, kp_angular), the same in every BLF release read; "
           "the BLF version names the IK the app is built against",
           "written for the joypad_control mode; copy the two IK files into autonomous/ or iFeel_joint_retargeting/ "
           "for those modes"),
)
