"""The exception every reader of user input raises."""


class InputError(ValueError):
    """Bad input from a user: the message names the item and what is allowed."""
