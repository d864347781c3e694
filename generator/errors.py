"""Errors raised by the generator. Every message says what was wrong, what was expected and the fix."""

from __future__ import annotations


class GeneratorError(Exception):
    """Base class of every generator error; ``hint-gen`` prints it as one paragraph and exits 1."""


class ConfigError(GeneratorError):
    """A simulation config that has an unknown key, a wrong type or a value out of range."""


class PolicyError(GeneratorError):
    """A behaviour policy file that is missing, corrupt or made by an unsupported version."""


class ReleaseError(GeneratorError):
    """A dataset release that cannot be written (unknown version, foreign folder, full disk)."""
