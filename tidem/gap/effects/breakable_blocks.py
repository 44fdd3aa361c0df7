"""Breakable rock blocks of S-RM: a block crushes into its member spheres when the largest
normal force on it reaches [rock] crushing_strength_kpa x d^2 (the paper's blocks never
break). The strength is the blocks' weakness, 1 / crushing strength (1/MPa; 0: blocks
never break), up to the weakness of blocks whose strength is the case's largest normal
stress (a contact force of sigma d^2 on a block is about what that stress puts on it)."""
from tidem.gap.effects import Effect


def weakness(strength_kpa: float) -> float:
    """1000 / x for x > 0, else 0: a crushing strength (kPa) to the weakness (1/MPa), and back."""
    return 1e3 / strength_kpa if strength_kpa > 0 else 0.0


EFFECT = Effect(
    name="breakable_blocks", key="rock.crushing_strength_kpa", unit="1/MPa",
    span=lambda case: (weakness(case.rock.crushing_strength_kpa), weakness(max(case.test.normal_stresses_kpa))),
    case_value=weakness,
    applies=lambda case: case.rock.content > 0,
    expected_signature="lowers the peak and the dilation of S-RM once blocks crush in the shear band, "
                       "most at the high normal stresses; nothing for soil")
