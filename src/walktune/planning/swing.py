"""Swing-foot profile: lift and lower with minimum jerk; move horizontally (minimum jerk too) over all of the
swing but its first and last 5 %, so the foot leaves and lands vertically (a foot that lands while still moving
forward pushes the robot back) and its horizontal speed is as low as the swing's time allows."""

from __future__ import annotations


LIFT_FRACTION = 0.45
# The horizontal motion's share of the swing. It was 0.15-0.80: a minimum-jerk move peaks at 15/8 of its mean
# speed, so a 0.44 m stride in a 0.3 s swing ran at 4.2 m/s and the swing hip at its 5.1 rad/s velocity limit,
# where the QP found no solution. Measured with the default gains (docs/robust.md "Measured", the swing's window):
# the envelope grid walks 142 of 160 gaits with 0.15-0.80, 154 with 0.10-0.90 and 157 with 0.05-0.95, none lost;
# 12 gaits beyond the old envelope x 20 draws of the real robot's error model: 57, 164 and 184 walks of 240.
HORIZONTAL_WINDOW = (0.05, 0.95)


def min_jerk(u: float) -> tuple[float, float]:
    """Value and derivative of the minimum-jerk blend on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    u2 = u * u
    return u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2)


def swing_state(
    tau: float,
    duration_s: float,
    start_xy: tuple[float, float],
    target_xy: tuple[float, float],
    start_yaw: float,
    target_yaw: float,
    height_m: float,
) -> tuple[float, float, float, float, float, float, float, float]:
    """x, y, z, yaw, vx, vy, vz, yaw rate at swing phase tau in [0, 1], as plain floats (this runs
    every control tick for each swinging foot; numpy's per-call cost dominates at this size)."""
    a, b = HORIZONTAL_WINDOW
    s, ds = min_jerk((tau - a) / (b - a))
    ds /= (b - a) * duration_s
    if not a < tau < b:
        ds = 0.0
    (x0, y0), (x1, y1) = start_xy, target_xy
    dx, dy = x1 - x0, y1 - y0
    if tau < LIFT_FRACTION:
        h, dh = min_jerk(tau / LIFT_FRACTION)
        dh /= LIFT_FRACTION * duration_s
    else:
        h, dh = min_jerk((1.0 - tau) / (1.0 - LIFT_FRACTION))
        h, dh = h, -dh / ((1.0 - LIFT_FRACTION) * duration_s)
    if not 0.0 < tau < 1.0:
        dh = 0.0
    return (x0 + s * dx, y0 + s * dy, height_m * h, start_yaw + s * (target_yaw - start_yaw),
            ds * dx, ds * dy, height_m * dh, ds * (target_yaw - start_yaw))


# Toe-off: the foot about to swing pitches heel-up about its toe edge over the double support before its lift, and
# back to flat by this share of its swing (the landing stays flat).
TOE_OFF_RELEASE = 0.6
TOE_OFF_RAMP_S = 0.2  # the heel rises over at most the last this many seconds before the lift ...
# ... and not within TOE_OFF_LOAD_S of the other foot's touch-down, which must take the load first, as long as that
# leaves it TOE_OFF_MIN_RAMP_S to rise (so double supports of 0.1 s or less keep rising from the touch-down).
# Measured (docs/robust.md "Measured", the two structural fixes): rising from the touch-down of a 0.2 s double
# support felled 0.5 s / 0.2 s / 0.40 m gaits on every held-out draw (0/20), waiting 0.1 s walks 18/20.
TOE_OFF_LOAD_S = 0.1
TOE_OFF_MIN_RAMP_S = 0.1


def toe_off_start(touch_down_s: float, lift_s: float) -> float:
    """When the trailing heel starts to rise in the double support from the other foot's touch-down to this
    foot's lift: the last ``TOE_OFF_RAMP_S`` before the lift, no sooner than ``TOE_OFF_LOAD_S`` after the
    touch-down unless that leaves less than ``TOE_OFF_MIN_RAMP_S``, and never before the touch-down."""
    double_support_s = lift_s - touch_down_s
    if double_support_s <= TOE_OFF_MIN_RAMP_S + 1e-9:
        return touch_down_s
    if double_support_s >= TOE_OFF_LOAD_S + TOE_OFF_RAMP_S - 1e-9:
        return lift_s - TOE_OFF_RAMP_S  # the same float as before the wait: such walks stay bit-identical
    return min(touch_down_s + TOE_OFF_LOAD_S, lift_s - TOE_OFF_MIN_RAMP_S)


def toe_off_pitch(pitch_rad: float, u: float, duration_s: float, lifting: bool) -> tuple[float, float]:
    """Heel-up pitch and its rate: rising with minimum jerk over the double support (``lifting``, u in [0, 1]
    over ``duration_s``), then falling to flat over the swing's first ``TOE_OFF_RELEASE`` (u: swing phase)."""
    if lifting:
        s, ds = min_jerk(u)
        return pitch_rad * s, pitch_rad * ds / duration_s if 0.0 < u < 1.0 else 0.0
    s, ds = min_jerk(u / TOE_OFF_RELEASE)
    rate = -pitch_rad * ds / (TOE_OFF_RELEASE * duration_s) if 0.0 < u < TOE_OFF_RELEASE else 0.0
    return pitch_rad * (1.0 - s), rate
