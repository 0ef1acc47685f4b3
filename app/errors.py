"""Errors the services raise; :mod:`app.api.errors` maps each to a status code."""


class NotFoundError(LookupError):
    """A requested resource does not exist (404). The message is shown to the client."""


class StorageIntegrityError(RuntimeError):
    """Stored data is missing, damaged or unreadable (500); it is never served."""


class ConflictError(RuntimeError):
    """The request conflicts with the resource's state (409), e.g. cancelling a job that
    has finished. The message is shown to the client."""


class NotReadyError(RuntimeError):
    """What was asked for is being prepared (503); ``retry_after_s`` is a hint or None."""

    def __init__(self, message: str, retry_after_s: int | None = None):
        super().__init__(message)
        self.retry_after_s = retry_after_s


class TaskFailedError(RuntimeError):
    """A task of the worker pool failed or did not finish in time; ``status_code`` is
    503 (the worker died, retry) or 504 (timeout). The message is shown to the client."""

    def __init__(self, message: str, status_code: int):
        super().__init__(message)
        self.status_code = status_code


class RejectedError(ValueError):
    """A request the service cannot act on (422): an uploaded detector that does not
    load, a dataset item that does not fit its scan, ... Nothing was stored."""
