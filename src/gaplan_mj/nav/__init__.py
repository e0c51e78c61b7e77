"""The robot's software, one component per job, none of it touching MuJoCo: the pose
estimator, the path followers, the drive base, the monitors, the sonar guard and the
supervisor's state machine, with the events they report."""
