"""Declared, validated configuration: one declaration per parameter (unit, range, meaning)."""

from uamctl.config.schema import ConfigError, param, load_section, describe

__all__ = ["ConfigError", "param", "load_section", "describe"]
