"""User-facing errors: one line, naming the file, key and value at fault."""


class ExogaitError(Exception):
    """An error caused by user input (a file, a key, a value).

    The CLI prints ``str(error)`` on one line and exits with status 2; no traceback.
    """
