"""Errors of the user's input, shared by every command: one line on stderr, exit code 2."""


class UserError(Exception):
    """A problem with the user's input: reported as one line, exit code 2."""
