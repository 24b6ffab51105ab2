"""Flight logs: ULog (PX4's format) and MAVLink .tlog, written while flying and read back."""
