"""The robot model: the SEA snake's URDF, its body in a PyBullet client, and torque sensing."""
