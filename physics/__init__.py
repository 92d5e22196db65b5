"""PyBullet rigid-body tractor-trailer built from URDF, steered by the kinematic package's driver."""
