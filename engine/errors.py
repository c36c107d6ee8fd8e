"""The one error type of mixmedia: its message is meant for the user, as one line."""


class MixmediaError(ValueError):
    """Bad input a user can fix: a file, a node, a parameter. The message names the culprit."""
