"""Coupled quadrotor + arm multibody physics on MuJoCo.

* :mod:`sitl.physics.frames` — the one NED/FRD <-> ENU/FLU conversion;
* :mod:`sitl.physics.mjcf` — the MJCF model generated from the vehicle file (names, joint order);
* :mod:`sitl.physics.plant` — the plant as a step function (``Plant``; public API at its top);
* :mod:`sitl.physics.disturbances` — wind, point masses, model errors, faults (TOML-loadable);
* :mod:`sitl.physics.wind` — the seeded turbulent-gust process.
"""
