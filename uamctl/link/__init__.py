"""The companion's MAVLink link to PX4: a sans-IO client core and thin asyncio transports."""
