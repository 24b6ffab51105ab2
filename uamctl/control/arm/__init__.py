"""Arm joint laws (seeds 002-004): NTSMC, classical SMC + gain validation, CTC, PID and the
adaptive barrier super-twisting global SMC, with servo-level outputs. See ``registry``."""
