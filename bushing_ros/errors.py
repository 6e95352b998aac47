"""Errors the user can act on. `bushing` turns a BadInput into one stderr line and exit code 2."""


class BadInput(ValueError):
    """Unreadable file, invalid parameters or programs, too little data: str() is one line that
    names the file / field / parameter and what is wrong."""
