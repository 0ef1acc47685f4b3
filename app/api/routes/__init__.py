"""One router per resource, mounted under ``/v1`` by :func:`app.main.create_app`."""
