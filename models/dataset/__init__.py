"""Annotated datasets: LabelMe documents paired with scans (DESIGN.md, "Dataset directory")."""
