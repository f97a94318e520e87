"""The simulated world: the robot backend (MuJoCo), the task API, geometry and test-time
perturbations. Depends on nothing else in srlab but its config and seeds."""
