"""State estimation on the companion: velocity from position-only sensors (backward Euler,
Kalman filter, Levant's differentiator) and the fusion of the autopilot's estimate."""
