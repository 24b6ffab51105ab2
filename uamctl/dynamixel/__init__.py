"""Dynamixel Protocol 2.0: codec, control tables, sans-IO bus master, serial transport, arm bus."""
