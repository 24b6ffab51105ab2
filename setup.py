"""The SITL's compiled, optional pieces (everything else is in pyproject.toml).

``sitl.servo._firmware``: the emulated servos' firmware step; ``sitl.physics._readout``: the
plant's truth readout, external forces and motor write (why each: docs/performance.md and the sources' headers).
``optional=True``: without a working C compiler the build of these extensions is skipped with a
warning and the install succeeds; ``sitl.native`` then finds none and the SITL uses the Python
code beside each (the same results). The companion (``uamctl``) never needs it. ``-ffp-contract=off``: no fused
multiply-add, so the C step does the Python step's double operations exactly (aarch64 and x86
with FMA would fuse them by default).
"""

from setuptools import Extension, setup

FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension("sitl.servo._firmware", sources=["sitl/servo/_firmware.c"], extra_compile_args=FLAGS, optional=True),
        Extension("sitl.physics._readout", sources=["sitl/physics/_readout.c"], extra_compile_args=FLAGS, optional=True),
    ]
)
