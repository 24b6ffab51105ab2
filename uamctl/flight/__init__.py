"""Flight: the flight-manager state machine, missions, the control loop, safety and the arm."""
