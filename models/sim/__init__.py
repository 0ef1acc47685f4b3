"""A synthetic indoor world: furniture, rooms, a rotating 2-D laser and an RGB-D camera,
with ground truth for everything they see."""
