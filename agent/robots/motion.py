"""How the robot moves and how long its actions take: one home for the motion constants.

Used by all three robots alike: the simulated robot's clock (`SimRobot`), the simulated Pepper's
services (how long `say` and `moveTo` block), and the real Pepper's waits (a call that should be
over by then, and is not, means the link is dead).
"""

from __future__ import annotations

#: Head sweep of the capture: HeadYaw angles (radians, + is left) reached at these fractions of
#: the clip. Pepper's head turns from centre to the left, then to the right, and back to centre.
SWEEP_ANGLES = (0.6, -0.6, 0.0)
SWEEP_FRACTIONS = (0.25, 0.75, 1.0)
#: How far the head turns each way in a sweep (radians): the first of SWEEP_ANGLES.
SWEEP_YAW = SWEEP_ANGLES[0]
#: The head's pitch while the robot looks around (radians; 0: level, < 0 looks up).
LOOK_PITCH = 0.0
#: How far the body turns (radians, in place) before a second look at a place.
LOOK_TURN = 0.8

#: Walking speed (m/s) and turning speed (rad/s) of the base: how long a move takes on the
#: simulated robots; a real Pepper's moveTo is waited for MOVE_WAIT_FACTOR times as long (plus the
#: call timeout) before its link counts as dead.
WALK_SPEED = 0.35
TURN_SPEED = 0.8
MOVE_WAIT_FACTOR = 2.0

#: Seconds of speech per character: as the simulated robots speak (SPEECH_S_PER_CHAR), and the
#: most a real Pepper's `say` is waited for, beyond the call timeout (SAY_WAIT_S_PER_CHAR).
SPEECH_S_PER_CHAR = 0.06
SAY_WAIT_S_PER_CHAR = 0.12


def sweep_keyframes(duration_s: float, yaw: float = SWEEP_YAW) -> tuple[list[float], list[float]]:
    """HeadYaw angles and their times (s) for a centre -> left -> right -> centre sweep."""
    angles = [yaw, -yaw, 0.0]
    duration = max(float(duration_s), 0.3)
    times = [round(f * duration, 6) for f in SWEEP_FRACTIONS]
    return angles, times


def move_s(x: float, y: float, theta: float) -> float:
    """Seconds a move by (x, y) metres and theta radians takes at WALK_SPEED and TURN_SPEED."""
    import math

    return math.hypot(x, y) / WALK_SPEED + abs(theta) / TURN_SPEED
