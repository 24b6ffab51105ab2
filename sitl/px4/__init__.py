"""Emulation of PX4 on the Pixhawk: commander, failsafes, controllers, allocator, parameters."""
