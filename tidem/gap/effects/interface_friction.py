"""Soil-rock interface friction of S-RM (the paper's 5 deg is an assumption)."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="interface_friction", key="rock.interface_friction_deg", unit="deg",
    span=lambda case: (case.rock.interface_friction_deg, 30.0),
    applies=lambda case: case.rock.content > 0,
    expected_signature="raises the peak and the dilation of S-RM with the rock content, not of soil")
