"""Drive the robot 1 m in each direction and a quarter turn; print commanded vs measured motion.

Run: python experiments/drive_the_robot.py
"""

import numpy as np

from omniq.sim.driving import drive
from omniq.sim.physics import OmniPhysics

SPEED = 0.5  # m/s
YAW_RATE = np.pi / 4  # rad/s
DRIVES = {  # name: (twist vx, vy, wz; seconds held). Ramp up + hold + ramp down = 1 m or pi/4.
    "forward 1 m": ((SPEED, 0.0, 0.0), 2.0),
    "backward 1 m": ((-SPEED, 0.0, 0.0), 2.0),
    "left 1 m": ((0.0, SPEED, 0.0), 2.0),
    "right 1 m": ((0.0, -SPEED, 0.0), 2.0),
    "diagonal 1 m": ((SPEED / np.sqrt(2), SPEED / np.sqrt(2), 0.0), 2.0),
    "turn pi/4": ((0.0, 0.0, YAW_RATE), 1.0),
    "arc": ((SPEED, 0.0, YAW_RATE), 2.0),
}

physics = OmniPhysics.load()
print(f"{'drive':14} {'commanded x y yaw':>28} {'moved x y yaw':>28} {'error':>7} {'tilt':>6}")
for name, (twist, seconds) in DRIVES.items():
    result = drive(physics, np.array(twist), seconds)
    cmd, moved = result.commanded_displacement, result.displacement
    error = np.linalg.norm(moved[:2] - cmd[:2]) + 0.15 * abs(moved[2] - cmd[2])  # 0.15 m: the chassis radius
    print(
        f"{name:14} {cmd[0]:+8.3f} {cmd[1]:+8.3f} {np.degrees(cmd[2]):+8.2f}°"
        f" {moved[0]:+8.3f} {moved[1]:+8.3f} {np.degrees(moved[2]):+8.2f}° {error * 100:6.2f}cm"
        f" {result.max_tilt_deg:5.2f}°"
    )
