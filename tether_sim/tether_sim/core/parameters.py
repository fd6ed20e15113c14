"""Physical parameters of the Shuttle-tether-subsatellite system, in SI units.

Defaults are the paper's (section III: R_B - R_E = 200 km, E = 7e10 N/m^2,
a = 6e-4 m, m = 5.76e-3 kg/m, C_D = C_d = 2).  The paper does not give the
subsatellite reference area S; Table 1's Pi_C range together with its Pi_A
range implies S = 1 m^2, the default here.  Earth constants: WGS-84
equatorial radius and gravitational parameter, IERS rotation rate; sea-level
density of the US Standard Atmosphere 1976.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

EARTH_RADIUS_M = 6_378_137.0
GRAVITATIONAL_PARAMETER_M3_S2 = 3.986004418e14
EARTH_ROTATION_RATE_RAD_S = 7.2921150e-5
SEA_LEVEL_DENSITY_KG_M3 = 1.225

#: Lowest altitude, in metres, the tether tip may reach at rest (the density table starts at 80 km).
MIN_TIP_ALTITUDE_M = 80_000.0


class ParameterError(ValueError):
    """A parameter value was rejected; the message names the parameter and the reason."""

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f"{name}: {reason}")
        self.name = name
        self.reason = reason


@dataclass(frozen=True)
class TetherParameters:
    """The dimensional parameter set (paper nomenclature in brackets)."""

    altitude_m: float = 200_000.0  # R_B - R_E
    length_m: float = 80_000.0  # l0, unstretched tether length
    youngs_modulus_pa: float = 7.0e10  # E
    diameter_m: float = 6.0e-4  # a
    linear_density_kg_m: float = 5.76e-3  # m
    tether_drag_coefficient: float = 2.0  # C_d
    damping_kg_s: float = 0.0  # c
    subsatellite_mass_kg: float = 1000.0  # M
    subsatellite_drag_coefficient: float = 2.0  # C_D
    subsatellite_area_m2: float = 1.0  # S
    earth_radius_m: float = EARTH_RADIUS_M  # R_E
    gravitational_parameter_m3_s2: float = GRAVITATIONAL_PARAMETER_M3_S2  # Pi (the paper's symbol)
    earth_rotation_rate_rad_s: float = EARTH_ROTATION_RATE_RAD_S  # Omega
    sea_level_density_kg_m3: float = SEA_LEVEL_DENSITY_KG_M3  # rho_1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f.name, f"must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f.name, f"must be finite, got {value!r}")
            if f.name in _NON_NEGATIVE:
                if value < 0:
                    raise ParameterError(f.name, f"must be >= 0, got {value!r}")
            elif value <= 0:
                raise ParameterError(f.name, f"must be > 0, got {value!r}")
        if self.length_m > self.altitude_m - MIN_TIP_ALTITUDE_M:
            raise ParameterError(
                "length_m",
                f"a {self.length_m / 1e3:g} km tether hanging from {self.altitude_m / 1e3:g} km "
                f"reaches below {MIN_TIP_ALTITUDE_M / 1e3:g} km (the atmosphere model's floor)",
            )
        if self.earth_rotation_rate_rad_s >= self.orbit_rate_rad_s:
            raise ParameterError("earth_rotation_rate_rad_s", "must be below the orbit rate (prograde orbit)")

    @property
    def orbit_radius_m(self) -> float:
        """R_B."""
        return self.earth_radius_m + self.altitude_m

    @property
    def orbit_rate_rad_s(self) -> float:
        """omega = (Pi / R_B^3)^(1/2), eq. (11)."""
        return math.sqrt(self.gravitational_parameter_m3_s2 / self.orbit_radius_m**3)

    @property
    def orbit_period_s(self) -> float:
        return 2.0 * math.pi / self.orbit_rate_rad_s

    @property
    def cross_section_m2(self) -> float:
        """A = pi a^2 / 4."""
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def axial_stiffness_n(self) -> float:
        """EA."""
        return self.youngs_modulus_pa * self.cross_section_m2

    @property
    def tension_scale_n(self) -> float:
        """Reference tension m omega^2 l0^2."""
        return self.linear_density_kg_m * self.orbit_rate_rad_s**2 * self.length_m**2

    def products(self) -> CharacteristicProducts:
        """The eight characteristic products of section II."""
        m, l0, w = self.linear_density_kg_m, self.length_m, self.orbit_rate_rad_s
        return CharacteristicProducts(
            Pi_M=m * l0 / self.subsatellite_mass_kg,
            Pi_S=self.axial_stiffness_n / (m * w**2 * l0**2),
            Pi_R=self.orbit_radius_m / self.earth_radius_m,
            Pi_l=self.orbit_radius_m / l0,
            Pi_A=self.sea_level_density_kg_m3 * self.tether_drag_coefficient * self.diameter_m * l0 / (2 * m),
            Pi_C=(
                self.subsatellite_drag_coefficient
                * self.subsatellite_area_m2
                / (self.tether_drag_coefficient * self.diameter_m * l0)
                if self.tether_drag_coefficient > 0
                else math.inf
            ),
            Pi_omega=1.0 - self.earth_rotation_rate_rad_s / w,
            Pi_d=self.damping_kg_s / (m * l0 * w),
        )

    def with_changes(self, **changes: Any) -> TetherParameters:
        """A validated copy with some fields changed; unknown names are rejected."""
        known = {f.name for f in fields(self)}
        for name in changes:
            if name not in known:
                raise ParameterError(name, f"unknown parameter (known: {', '.join(sorted(known))})")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


_NON_NEGATIVE = {
    "damping_kg_s",
    "tether_drag_coefficient",
    "subsatellite_drag_coefficient",
    "subsatellite_area_m2",
    "earth_rotation_rate_rad_s",
}


@dataclass(frozen=True)
class CharacteristicProducts:
    """Pi_M = m l0/M, Pi_S = EA/(m w^2 l0^2), Pi_R = R_B/R_E, Pi_l = R_B/l0,
    Pi_A = rho_1 C_d a l0/(2m), Pi_C = C_D S/(C_d a l0), Pi_omega = 1 - Omega/w,
    Pi_d = c/(m l0 w) (section II)."""

    Pi_M: float
    Pi_S: float
    Pi_R: float
    Pi_l: float
    Pi_A: float
    Pi_C: float
    Pi_omega: float
    Pi_d: float

    @property
    def altitude(self) -> float:
        """Shuttle altitude in units of l0: Pi_l (1 - 1/Pi_R), eq. (16c)."""
        return self.Pi_l * (1.0 - 1.0 / self.Pi_R)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


#: Table 1 of the paper, as printed, except Pi_omega (printed 9.38e-2 to 9.58e-2, read as 0.938 to 0.958).
TABLE1_RANGES: dict[str, tuple[float, float]] = {
    "Pi_M": (6e-2, 3.0),
    "Pi_S": (57.0, 1.2e4),
    "Pi_R": (1.03, 1.04),
    "Pi_l": (66.0, 700.0),
    "Pi_A": (1.3e3, 1.3e4),
    "Pi_C": (1.7e-2, 1.7e-1),
    "Pi_omega": (0.938, 0.958),
    "Pi_d": (1.0, 30.0),
}
