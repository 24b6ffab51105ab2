"""Replay of flight logs: extract the flown state, references and modes from PX4 ULogs, uamctl
ULogs and MAVLink tlogs; run laws open-loop over the logged states; metrics and plots."""
