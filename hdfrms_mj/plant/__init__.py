"""The plant: MJCF model of the arm, payload schedules, hydraulic actuators, sensors."""
