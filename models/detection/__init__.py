"""Object detection: fragment features, JointBoost with shared stumps (Sec. III-B of
paper 000), Hough voting, NMS, multiview grouping and the detector pipeline."""
