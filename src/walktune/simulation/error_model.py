"""The real robot's error model: the ways a real iCub or ergoCub differs from the model walktune simulates.

A named perturbation set, usable wherever a ``--perturb`` spec is (tasks, ``tune``, ``validate``):
``PerturbationSpec.parse("real")`` is ``REAL_ROBOT``; ``real,KIND=SIZE,...`` changes some of its sizes. Each kind and size, with where it comes from
(``simulation.perturbations`` says how each kind is drawn and applied):

==============  ==========  ==========================================================================
kind            size        source / reasoning
==============  ==========  ==========================================================================
encoder         1 mrad      iCub's joints read 12-bit absolute magnetic encoders (0.088 deg = 1.5 mrad a
                            count, quantisation std 0.44 mrad) behind harmonic drives with some backlash:
                            about 1 mrad std per joint, white, through the leg odometry's kinematics;
                            velocities 20 mrad/s (the encoder noise through a 50 ms differentiating filter)
ft              0.5 N       iCub's six-axis foot FT sensors (strain gauges, 16-bit): about 0.5 N std per
                            force channel after filtering, 0.01 N m per torque channel; the ZMP is
                            computed from the noisy wrenches
imu             5 mrad      an IMU's static orientation error is about 0.3-0.5 deg: a constant bias per
                            trial U(-5, 5) mrad per axis plus 5 mrad white noise, on the torso and the
                            base estimate
latency         10 ms       sensing: YARP ports and the CAN bus, U(0, 10 ms) per trial
actuation       10 ms       actuation: the command's way back to the motor boards, U(0, 10 ms); with the
                            sensing delay, 0-20 ms round trip (the real stacks run 1-10 ms loops)
mass            5 %         each body's mass and inertia: a CAD-derived URDF misses cables, screws and
                            electronics; identified iCub link parameters differ by several percent
com_offset      1 cm        each body's CoM moved by U(-1, 1) cm per axis (CAD against identified CoMs)
friction        0.5         floor friction x U(0.5, 1.5): covers the 0.5-1.2 x of real floors (tiles,
                            linoleum, a lab's mats) and the stiffer contact of high friction
joint_friction  0.3 N m     Coulomb friction per leg, torso and arm joint, x U(0.5, 1.5): the URDF has
                            none; harmonic drives show some tenths of a N m at the joint (assumed size,
                            no identified value in our notes)
joint_damping   0.3 N m s   viscous friction per joint, x U(0.5, 1.5) (assumed, as above)
stiffness       10 %        each position servo's kp x U(0.9, 1.1): the low-level PID gains and the
                            drives' elasticity are not those of the model. At +-20 % the default gains
                            fall inside their own envelope (walk-0.35: 4 of 8 draws of the whole model,
                            3 of 4 with the stiffness error alone; 8 of 8 at +-10 %): ``real,stiffness=0.2``
                            is that harsher model
tilt            0.01 rad    the floor tilted U(0, 0.57 deg) in a random direction; the IMU is aligned to
                            the floor, so the controller cannot see it
push            20 N        small pushes of 0.1 s at a random time and direction (a cable, a hand)
==============  ==========  ==========================================================================

Draws use common random numbers as every perturbation does: trial j of a study meets the same errors for
every gain vector (``trial_seed``), and ``validate`` draws from another stream (held out).
"""

from __future__ import annotations

REAL_ROBOT = ("encoder=0.001,ft=0.5,imu=0.005,latency=0.01,actuation=0.01,mass=0.05,com_offset=0.01,"
              "friction=0.5,joint_friction=0.3,joint_damping=0.3,stiffness=0.1,tilt=0.01,push=20")

ERROR_MODELS: dict[str, str] = {"real": REAL_ROBOT}


def named_error_model(name: str) -> str | None:
    """The spec text of a named error model (``real``), or None when ``name`` is not one."""
    return ERROR_MODELS.get(name.strip().lower())


__all__ = ["ERROR_MODELS", "REAL_ROBOT", "named_error_model"]
