"""The science of scandet: pure functions and estimators on numpy arrays."""
