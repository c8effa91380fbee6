"""The one exception type that means "the user's input is wrong" (standard library only).

The `drillpinn` command and every stage's `main()` turn an `InputError` (and `ConfigError`, one
of its kinds) into exit status 2 and a one-line message naming the input and what is wrong;
any other exception is a bug and shows as one, with its traceback.

`InputError` derives from `ValueError` so that library callers that catch `ValueError` keep
working; the command catches `InputError` only.
"""

from __future__ import annotations


class InputError(ValueError):
    """A file, value or option given by the user is missing, unreadable or invalid."""
