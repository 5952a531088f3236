"""Errors a user can act on. The CLI prints their message as one line and exits non-zero."""


class HulidarError(Exception):
    """Base of every error whose message is meant for the user (no traceback shown)."""

    exit_code = 1


class InputError(HulidarError):
    """A recording (bag, CSV) that cannot be read; the message names the file and topic."""


class ProcessingError(HulidarError):
    """A walk that the estimation cannot handle."""
