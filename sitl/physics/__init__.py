"""Coupled quadrotor + arm multibody physics on MuJoCo."""
