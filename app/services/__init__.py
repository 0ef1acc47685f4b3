"""Use cases behind the routes: plain functions on a session and the blob store."""
