"""MAVLink: the pymavlink codec wrapper, PX4 mode packing, and the sans-IO endpoint."""
