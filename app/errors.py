"""Errors the services raise; :mod:`app.api.errors` maps each to a status code."""


class NotFoundError(LookupError):
    """A requested resource does not exist (404). The message is shown to the client."""


class StorageIntegrityError(RuntimeError):
    """Stored data is missing, damaged or unreadable (500); it is never served."""
