"""iCub's centroidal-mpc-walking app (ICRA 2022): BLF's CentroidalMPC -> CoM-ZMP -> QP IK, on iCubGenova09.

Layout read from ami-iit/paper_romualdi_2022_icra_centroidal-mpc-walking at 0bed18c, robots/iCubGenova09:
``centroidal_mpc_walking.ini`` (CoM-ZMP gains), ``ik.ini`` (groups fixed in the app's code: L_FOOT, R_FOOT,
COM_TASK, CHEST_TASK; no root height task), ``centroidal_mpc.ini`` (MPC weights at the top level). The app's
Dockerfile pins BLF commit 6cfe29f (v0.3.0-42, Sept. 2021), whose CentroidalMPC reads the older keys
(``controller_sampling_time``, ``controller_horizon``) and has no force-symmetry weight. BLF released its
CentroidalMPC in v0.14.0 (July 2023) with ``sampling_time``/``time_horizon`` and ``contact_force_symmetry_weight``;
``solver_name`` is required from v0.17.0. Those are the versions this format knows.
"""

from __future__ import annotations

from walktune.deploy.stack import GainKey, StackFormat, released

OLD = "6cfe29f"
MAIN = "centroidal_mpc_walking.ini"
IK = "ik.ini"
MPC = "centroidal_mpc.ini"

_COMMON = (
    GainKey(MAIN, "COM_ZMP_CONTROLLER", "com_gain", ("k_com", "k_com")),
    GainKey(MAIN, "COM_ZMP_CONTROLLER", "zmp_gain", ("k_zmp", "k_zmp")),
    GainKey(IK, "L_FOOT", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "L_FOOT", "kp_angular", ("k_foot_angular",)),
    GainKey(IK, "R_FOOT", "kp_linear", ("k_foot_linear",)),
    GainKey(IK, "R_FOOT", "kp_angular", ("k_foot_angular",)),
    GainKey(IK, "COM_TASK", "kp_linear", ("k_com_qp",)),
    GainKey(IK, "CHEST_TASK", "kp_angular", ("k_torso_angular",)),
    GainKey(MPC, "", "com_weight", ("w_linear_momentum_xy", "w_linear_momentum_xy", "w_linear_momentum_z")),
    GainKey(MPC, "", "contact_position_weight", ("w_contact_position",)),
    GainKey(MPC, "", "force_rate_of_change_weight", ("w_force_rate_xy", "w_force_rate_xy", "w_force_rate_z")),
    GainKey(MPC, "", "angular_momentum_weight", ("w_angular_momentum",)),
)
_SYMMETRY = GainKey(MPC, "", "contact_force_symmetry_weight", ("w_force",))
_NO_ROOT = "the app's IK has no root (torso height) task"


def _table(version: str) -> tuple[GainKey, ...]:
    return _COMMON if version == OLD else _COMMON + (_SYMMETRY,)


def _missing(version: str) -> dict[str, str]:
    out = {"k_torso_height": _NO_ROOT}
    if version == OLD:
        out["w_force"] = f"BLF {OLD}'s CentroidalMPC has no contact_force_symmetry_weight (added in v0.14.0)"
    return out


FORMAT = StackFormat(
    name="blf-centroidal-mpc",
    stack="ami-iit/paper_romualdi_2022_icra_centroidal-mpc-walking 0bed18c",
    robots="iCubGenova09, iCubGazeboV3",
    versions=(OLD, *released("0.14.0")),
    default_version=OLD,
    table=_table,
    missing=_missing,
    notes=("with BLF 0.14.0 or later centroidal_mpc.ini also needs sampling_time and time_horizon (instead of "
           "controller_sampling_time and controller_horizon), and from 0.17.0 solver_name: not gains, not written",),
)
