"""PyBullet rigid-body tractor-trailer built from URDF, steered by the kinematic driver.

``physics.urdf_gen`` writes the URDF from ``VehicleParams`` and a ``VehicleBuild``;
``physics.sim`` runs it in a DIRECT client, closed around the same HODF driver object that
the kinematic models use. Depends on ``kinematic`` only.
"""
