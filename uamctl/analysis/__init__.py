"""Performance indices shared by studies, replay and the demo (control-spec §2.1, §3.1, §5)."""
