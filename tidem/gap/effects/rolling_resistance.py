"""Rolling resistance (a stand-in for grain angularity): the rolling-moment limit eta_roll."""
from tidem.gap.effects import Effect

EFFECT = Effect(
    name="rolling_resistance", key="soil.eta_roll", unit="-",
    span=lambda case: (case.soil.eta_roll if case.soil.rolling else 0.0, 0.5),
    fixed={"soil.rolling": True},
    expected_signature="raises the peak and the dilation, the residual less; strain at peak grows")
