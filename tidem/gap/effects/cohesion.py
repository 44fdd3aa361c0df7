"""Inter-particle cohesion: the bond strength Cn = Cs of the soil contacts."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="cohesion", key="soil.cohesion_kpa", unit="kPa",
    span=lambda case: (case.soil.cohesion_kpa, 60.0),
    expected_signature="adds to the peak at every normal stress alike (envelope cohesion), little to the residual")
