"""Loading rate / inertia: the inertial number that sets the shear speed."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="loading_rate", key="test.inertial_number", unit="-",
    span=lambda case: (case.test.inertial_number, 1e-2),
    expected_signature="a stiffer, higher and noisier curve, most at the low normal stresses (dynamic stresses)")
