"""The robot the plans are judged for: a Franka Emika Panda with the Franka Hand.

Cartesian limits of the end effector, from Franka's datasheet (robot and interface specifications); the
execution gates of ``mftool sim check`` and the expert's time scaling both read them from here.
"""

#: Largest translational speed of the end effector (m/s).
MAX_SPEED_MPS = 1.7
#: Largest rotational speed of the end effector (rad/s).
MAX_ANGULAR_SPEED_RPS = 2.5
#: Largest translational acceleration (m/s^2).
MAX_ACCEL_MPS2 = 13.0
#: Largest rotational acceleration (rad/s^2).
MAX_ANGULAR_ACCEL_RPS2 = 25.0
#: The Franka Hand's finger opening (m): fully closed to fully open.
HAND_OPENING_M = (0.0, 0.08)
