"""Values printed in the paper, transcribed from its Tables 3 and 4 (the oracle of the comparisons).

Table 3: dimensional eigenvalues n +- i phi (1/s, rad/s) of the first mode and of the first
predominantly longitudinal mode ("Eigenvectors" in the header is a misprint for eigenvalues).
Table 4: end-point components x_r, y_r of the first three eigenvectors, l0 = 90 km, M = 1000 kg,
c = 0, without (C_d = C_D = 0) and with (C_d = C_D = 2) aerodynamics; the header frequencies
1.77, 8.40, 11.50 are dimensionless.  Each printed "a +- b i" is a conjugate pair: only the
magnitudes of the real and imaginary parts are comparable.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Table3Row:
    length_km: float
    mass_kg: float
    damping_kg_s: float
    first: complex  # n + i phi, 1/s and rad/s
    longitudinal: complex


TABLE3: tuple[Table3Row, ...] = (
    Table3Row(80, 1000, 0, 3.22e-6 + 2.03e-3j, -4.43e-6 + 1.47e-2j),
    Table3Row(80, 1000, 2, 2.99e-6 + 2.03e-3j, -4.27e-4 + 1.46e-2j),
    Table3Row(80, 250, 0, -8.99e-7 + 2.08e-3j, -1.51e-6 + 2.35e-2j),
    Table3Row(80, 250, 2, -1.26e-6 + 2.08e-3j, -2.32e-3 + 2.37e-2j),
    Table3Row(40, 1000, 0, 1.68e-8 + 2.04e-3j, -7.80e-8 + 2.15e-2j),
    Table3Row(40, 1000, 2, -3.57e-8 + 2.04e-3j, -4.63e-4 + 2.15e-2j),
    Table3Row(40, 250, 0, -1.30e-7 + 2.05e-3j, -9.32e-8 + 3.88e-2j),
    Table3Row(40, 250, 2, -1.49e-7 + 2.05e-3j, -1.49e-3 + 3.87e-2j),
)

TABLE4_CASE = {"length_km": 90.0, "mass_kg": 1000.0, "damping_kg_s": 0.0}
#: Dimensionless frequencies printed in Table 4's header.
TABLE4_FREQUENCIES = (1.77, 8.40, 11.50)
#: aerodynamics on? -> per mode (x_r, y_r)
TABLE4: dict[bool, tuple[tuple[complex, complex], ...]] = {
    False: (
        (2.3e-3 + 9.6e-9j, 0 + 8.5e-2j),
        (1.4e-5 + 1.4e-8j, 3.7e-9 + 2.6e-3j),
        (0 + 1.4e-2j, 2.4e-3 + 1.5e-9j),
    ),
    True: (
        (2.3e-3 + 5.8e-3j, 8.4e-4 + 8.3e-2j),
        (1.7e-5 + 7.5e-3j, -2.5e-4 + 2.7e-3j),
        (-2.6e-5 + 1.4e-2j, 2.5e-3 + 5.9e-4j),
    ),
}
