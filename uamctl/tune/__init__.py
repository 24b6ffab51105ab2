"""Gain tuning of the laws with CMA-ES (``uamctl tune``): objectives, the parallel search, gains files."""
