"""Errors the user can act on. `bushing` turns a BadInput into one stderr line and exit code 2."""


MAX_MESSAGE_CHARS = 2000


class BadInput(ValueError):
    """Unreadable file, invalid parameters or programs, too little data: str() is one line that
    names the file / field / parameter and what is wrong.

    The message quotes what the user gave (a key, an id, a value), which may hold line breaks or
    be huge: it is kept to one line (breaks shown as \\n) of at most MAX_MESSAGE_CHARS."""

    def __init__(self, *args):
        if len(args) == 1 and isinstance(args[0], str):
            text = args[0].replace("\r", "\\r").replace("\n", "\\n")
            if len(text) > MAX_MESSAGE_CHARS:
                text = text[:MAX_MESSAGE_CHARS - 3] + "..."
            args = (text,)
        super().__init__(*args)


def one_line(exc, limit: int = MAX_MESSAGE_CHARS) -> str:
    """An exception's text on one line (whitespace runs, line breaks too, become one space)."""
    return " ".join(str(exc).split())[:limit]
