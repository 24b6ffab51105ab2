"""Emulated Dynamixel servo bus: XL430 devices with a firmware model, the bus, a pty host."""
