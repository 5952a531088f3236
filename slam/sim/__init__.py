"""The simulator: a head moving through a floor plan, the IMU and lidar it would record,
and the ground truth beside it (INTERFACE.md, "A simulated walk")."""
