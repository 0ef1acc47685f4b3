"""RGB-D frames (paper 001): the frame type and its files, and the depth-only
segmentation into object hypotheses."""
