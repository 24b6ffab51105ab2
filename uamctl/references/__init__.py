"""Reference generators: pure functions of time giving consistent position, velocity, acceleration.

``hover``, ``square`` and ``spiral`` (seed 000), ``attitude_sinusoid`` (seed 001), ``waypoints``
(CSV files), ``lspb`` (seed 003, joints). Each position trajectory has ``sample(t_s) ->
PositionReference``; attitude trajectories ``sample(t_s) -> AttitudeReference``.
"""
