"""The servo amplifier: from the controller's force command to the motor's armature current."""

from __future__ import annotations

from collections.abc import Sequence


class Drive:
    """Ideal current amplifier with a current limit.

    The controller commands a force u [N]; the drive knows the nominal force constant Kmu
    (Table 1, eq. 3: u = Kmu*i_a) and sets ``i_a = u/Kmu``, clipped to the current limit. If the
    motor's real torque constant (the MJCF gear) differs from the nominal one, the force differs
    too, as on a real machine.

    Args:
        force_constants_N_per_A: nominal Kmu of each axis [N/A].
        current_limits_A: largest |i_a| of each axis [A] (the model's ctrlrange).
    """

    def __init__(self, force_constants_N_per_A: Sequence[float], current_limits_A: Sequence[float]):
        self.force_constants_N_per_A = tuple(force_constants_N_per_A)
        self.current_limits_A = tuple(current_limits_A)

    def reset(self) -> None:
        """The ideal drive has no state."""

    @property
    def force_limits_N(self) -> tuple[float, ...]:
        """Largest force the drive commands on each axis [N]."""
        return tuple(k * i for k, i in zip(self.force_constants_N_per_A, self.current_limits_A))

    def currents(self, force_N: Sequence[float]) -> list[float]:
        """Armature current [A] for each axis's force command [N]."""
        return [max(-lim, min(lim, u / k))
                for u, k, lim in zip(force_N, self.force_constants_N_per_A, self.current_limits_A)]
