"""The UAM model: vehicle parameters, arm kinematics and the quadrotor + arm dynamics."""
