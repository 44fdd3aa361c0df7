"""The opening between the upper and lower half boxes (up to 0.9 of the smallest sphere
diameter, the most a gap may be without losing spheres)."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="box_gap", key="box.gap", unit="m",
    span=lambda case: (case.box.gap, 0.9 * 2 * min(case.soil.radius_min,
                                                     case.rock.radius_min if case.rock.content > 0 else 1.0)),
    expected_signature="lowers the peak and the stiffness (a thicker, freer shear zone), less dilation")
