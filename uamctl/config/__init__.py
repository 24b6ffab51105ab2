"""Declared, validated configuration: one declaration per parameter (unit, range, meaning)."""

from uamctl.config.schema import ConfigError, describe, load_section, param

__all__ = ["ConfigError", "param", "load_section", "describe"]
