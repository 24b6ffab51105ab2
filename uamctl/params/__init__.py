"""Autopilot parameter metadata (PX4) shared by the companion and the SITL."""
