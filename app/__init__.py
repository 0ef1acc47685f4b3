"""The scandet HTTP service: settings, database, blob store and the FastAPI app."""
