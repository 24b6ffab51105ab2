"""The one compiled, optional piece of the SITL (everything else is in pyproject.toml).

``sitl.servo._firmware``: the emulated servos' firmware step in C (why: docs/performance.md).
``optional=True``: without a working C compiler the build of this extension is skipped with a
warning and the install succeeds; ``sitl.servo.firmware_bank`` then uses the Python step (the
same results). The companion (``uamctl``) never needs it. ``-ffp-contract=off``: no fused
multiply-add, so the C step does the Python step's double operations exactly (aarch64 and x86
with FMA would fuse them by default).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "sitl.servo._firmware",
            sources=["sitl/servo/_firmware.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
