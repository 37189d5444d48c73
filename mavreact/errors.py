"""Errors a user can act on. The CLI prints them as one line and exits non-zero."""


class UserError(Exception):
    """Bad input or a refused operation: the message says what is wrong and where."""

    exit_code = 2


class OperationFailed(UserError):
    """A well-formed request that the vehicle or a process refused or failed."""

    exit_code = 1
