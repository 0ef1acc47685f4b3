"""Reclassification of low-confidence detections (paper 000, Section IV)."""
