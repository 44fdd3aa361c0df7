"""Shear-box wall friction: the sample's friction on the box walls and platen."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="wall_friction", key="wall.friction_deg", unit="deg",
    span=lambda case: (case.wall.friction_deg, 35.0),
    expected_signature="an apparent cohesion and strength along the whole curve, residual included")
