"""The discretized tether model: one right-hand side for simulation, equilibrium and linearization.

Dimensionless variables (section II): length l0, time 1/omega, tension
m omega^2 l0^2.  Node 1 sits at the Shuttle (eq. 5); the state holds the
N - 1 moving nodes i = 2..N in blocks (`layout.StateLayout`),

    xi = (x_2..x_N, y_2..y_N, z_2..z_N, u_2..u_N, v_2..v_N, w_2..w_N),        6(N-1) unknowns,

z along the orbit normal (z = x cross y); the planar model (the paper's, eq. 24) is
(x, y, u, v), 4(N-1) unknowns.  Every method also accepts a batch of states as
the columns of a (size, k) array, which is how the exact complex-step Jacobian is formed.

The accelerations are the sum of three physical terms: the tether's elastic and damping force
(eqs. 4, 14, 15, 17, 18), gravity gradient and Coriolis in the rotating frame (3x + 2v, -2u, -z),
and aerodynamic drag (eqs. 9, 12, 13, 16, 17).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .atmosphere import Atmosphere, AtmosphereOptions
from .layout import StateLayout
from .parameters import CharacteristicProducts, TetherParameters
from .quadrature import (
    NodeDistribution,
    cumulative_integration_matrix,
    derivative_matrix,
    forward_derivative_matrix,
    node_positions,
)
from .reel import ReelLaw, ScaledReel

Reading = Literal["paper", "consistent"]
#: How the damping term of eq. (4) is read: "paper", c s-dot (the rate of the stretched arc length,
#: as the paper linearized it, Table 2); "kelvin_voigt", c l0 eps-dot (the strain rate, from a Rayleigh
#: dissipation function, dissipative by construction; the two agree for a uniform strain rate).
DampingModel = Literal["paper", "kelvin_voigt"]
DAMPING_MODELS: tuple[str, ...] = ("paper", "kelvin_voigt")
#: How rhs evaluates a single real state: "auto" (compiled where available), "numpy", "compiled".
Backend = Literal["auto", "numpy", "compiled"]
Array = NDArray

#: Step of the complex-step derivative: exact to round-off for any step below ~1e-20.
COMPLEX_STEP = 1e-30
#: Strain width of the slack ramp: the tension EA eps + damping goes to zero smoothly (C^1) over
#: +-this strain instead of turning negative (a tether cannot push).  Any state whose constitutive
#: tension exceeds EA times this width (2e-4 N for the paper's tether) is untouched by it.
SLACK_STRAIN_WIDTH = 1e-8
#: Entries a reeled state adds at its end: lambda = l/l0 and lambda-dot = l-dot/(omega l0).
#: Nodes of the upwind derivative of the transport while retrieving (outflow_operator): order 2.  The
#: collocation's own derivative there takes the Shuttle's material velocity at an outflow boundary, and its
#: frozen spectrum grows (20 km / 1000 kg at -1 m/s, Chebyshev: max n 1.9 omega at N = 20, 8.4 at N = 40);
#: with this one max n is 0.021 omega at N = 12 to 60 (global and L = 5), about l-dot / (2 l), the frozen
#: growth of a shortening string's waves.  On L = 3 grids 3 forward nodes still grow with N (0.05 to 0.26
#: omega at N = 12 to 60), 2 do not (0.018 at N = 60): they take 2.
OUTFLOW_STENCIL = 3
REEL_STATES = 2


def slack_ramp(tension: Array, width: float) -> Array:
    """max(0, tension) made C^1 over [-width, width]: 0 below, (tension + width)^2 / (4 width) inside,
    tension above.  Each branch is analytic, so the complex-step Jacobian of the branch taken is exact."""
    real = np.real(tension)
    if np.all(real >= width):  # taut everywhere, the usual case: nothing to do
        return tension
    inside = (tension + width) ** 2 / (4.0 * width)
    return np.where(real >= width, tension, np.where(real <= -width, 0.0, inside))


def slack_potential(strain: Array, width: float) -> Array:
    """The strain energy per unit Pi_S whose derivative is slack_ramp(eps) / Pi_S: eps^2 / 2 where taut
    (so taut energies are unchanged), its C^2 continuation over the ramp and a constant where slack."""
    inside = (strain + width) ** 3 / (12.0 * width) - width * width / 6.0
    return np.where(strain >= width, 0.5 * strain * strain, np.where(strain <= -width, -width * width / 6.0, inside))


@dataclass(frozen=True)
class ModelOptions:
    """Model variants of the paper.

    reading: "paper" takes the outer derivative d/ds in eqs. (14)-(15) with
    respect to the stretched arc length, (1 + eps)^-1 d/ds0, as the paper
    linearized it (Table 2); "consistent" takes d/ds0 with m per unit
    unstretched length and drag per unit current length times (1 + eps), the
    reading with an exact Jacobi integral.
    damping_model: "kelvin_voigt" (default), tau = EA eps + c l0 eps-dot (dimensionless Pi_S eps +
    Pi_d eps-dot), the gradient of the Rayleigh function (1/2) int c l0 eps-dot^2 ds0, which only
    removes energy (c l0 so that a uniform strain rate, s-dot = l0 eps-dot at the end, gives the
    tension of the paper's law); "paper", tau = EA eps + c s-dot
    (eq. 4 as printed), whose discretization makes the unresolved top of the spectrum grow: it is
    kept to reproduce Table 3.
    massless_tether: Fig. 6 case 1, a straight massless spring to the subsatellite.
    planar: True keeps the paper's planar model (state 4(N-1)); False (default) adds the orbit-normal
    coordinate z and its rate w at every moving node (state 6(N-1)).
    atmosphere: the density profile rho(h) of eq. (12) (US Standard Atmosphere 1976 or NRLMSIS 2.1).
    """

    reading: Reading = "paper"
    tether_aerodynamics: bool = True
    subsatellite_aerodynamics: bool = True
    damping: bool = True
    massless_tether: bool = False
    damping_model: DampingModel = "kelvin_voigt"
    planar: bool = False
    atmosphere: AtmosphereOptions = field(default_factory=AtmosphereOptions)

    def __post_init__(self) -> None:
        if not isinstance(self.atmosphere, AtmosphereOptions):
            raise ValueError(f"atmosphere: must be AtmosphereOptions, got {self.atmosphere!r}")
        if self.reading not in ("paper", "consistent"):
            raise ValueError(f"reading: unknown '{self.reading}' (paper or consistent)")
        if self.damping_model not in DAMPING_MODELS:
            raise ValueError(f"damping_model: unknown '{self.damping_model}' (paper or kelvin_voigt)")


#: Largest stencil on uniform nodes.  Equally spaced Lagrange weights grow like 2^L, and so does the
#: round-off they amplify: at L = 25 the first frequencies without drag still match Chebyshev nodes to
#: 1e-8, from L = 26 on, global or local, Newton no longer reaches the equilibrium with drag.  (With drag,
#: wide uniform stencils converge poorly even below this: equispaced interpolation of the tabulated
#: atmosphere, which is not analytic, diverges, Runge's phenomenon.)
MAX_UNIFORM_STENCIL = 25


@dataclass(frozen=True)
class Discretization:
    """N nodes, stencils of L adjacent nodes (None: L = N, global), node distribution.

    The default, global Lagrange polynomials on Chebyshev-Gauss-Lobatto nodes, is free of the
    spurious modes that local stencils (L = 3, 5) produce in the collocated flux form: twins of
    the physical modes from odd-even decoupling, and on uniform nodes with L >= 5 a growing
    high-frequency mode from the one-sided end stencils.  L = 3, 5 remain available to
    reproduce the paper's discretization.  Uniform nodes take at most MAX_UNIFORM_STENCIL per stencil.
    """

    nodes: int = 20
    stencil: int | None = None
    distribution: NodeDistribution = "chebyshev"

    def __post_init__(self) -> None:
        if isinstance(self.nodes, bool) or not isinstance(self.nodes, int) or not 3 <= self.nodes <= 400:
            raise ValueError(f"nodes: N must be an integer in [3, 400], got {self.nodes!r}")
        if self.stencil is not None and (
            isinstance(self.stencil, bool) or not isinstance(self.stencil, int) or not 3 <= self.stencil <= self.nodes
        ):
            raise ValueError(f"stencil: L must be an integer in [3, N={self.nodes}], got {self.stencil!r}")
        node_positions(3, self.distribution)  # validates the name
        if self.distribution == "uniform" and self.stencil_size > MAX_UNIFORM_STENCIL:
            raise ValueError(
                f"discretization: uniform nodes are ill-conditioned (Runge) in stencils of more than "
                f"{MAX_UNIFORM_STENCIL} nodes, global or local, got L = {self.stencil_size}; "
                f"use chebyshev nodes or L <= {MAX_UNIFORM_STENCIL}"
            )

    @property
    def stencil_size(self) -> int:
        """L, the number of adjacent nodes per derivative."""
        return self.nodes if self.stencil is None else self.stencil


#: Below this fraction of non-zeros a Jacobian counts as sparse (for the solvers that use its pattern).
SPARSE_FRACTION = 0.25
#: The Jacobian is formed by coloured columns when they take at most this fraction of the evaluations of
#: one per column (local stencils: a few per cent; a global stencil without damping about half, the
#: velocity columns, which act on their own node alone, sharing colours).
COLOURED_FRACTION = 0.75
#: Colourings kept per sparsity pattern (TetherModel._sparsity_key), shared by the models of a process.
MAX_COLOURINGS = 32
_COLOURINGS: dict[tuple, ColumnColouring | bool] = {}
_COLOURINGS_LOCK = threading.Lock()


@dataclass(frozen=True)
class ColumnColouring:
    """A Jacobian's non-zeros (rows, cols), the colour of each column (columns of one colour share no
    row) and the number of colours; `seeding` keeps, per number of leading columns asked, the seeds and
    the scatter from the compressed evaluation to the matrix (found once, shared by the models of one
    sparsity pattern)."""

    rows: Array
    cols: Array
    colour: Array
    count: int
    _seedings: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def pattern(self) -> tuple[Array, Array, Array, int]:
        return self.rows, self.cols, self.colour, self.count

    def seeding(self, columns: int) -> tuple[Array, Array, Array]:
        """(seeds: one column a colour of the first `columns` columns, flat indices into the Jacobian's
        first `columns` columns, flat indices into the compressed evaluation they come from)."""
        seeding = self._seedings.get(columns)
        if seeding is None:
            groups, group_of = np.unique(self.colour[:columns], return_inverse=True)
            seeds = np.zeros((self.colour.size, groups.size))
            seeds[np.arange(columns), group_of] = 1.0
            asked = self.cols < columns
            rows, cols = self.rows[asked], self.cols[asked]
            seeding = (seeds, rows * columns + cols, rows * groups.size + group_of[cols])
            for a in seeding:
                a.setflags(write=False)
            self._seedings[columns] = seeding
        return seeding


def _column_colouring(jac: Array) -> ColumnColouring | bool:
    """The greedy colouring of the pattern's columns, or False where it saves too few evaluations
    (COLOURED_FRACTION)."""
    import scipy.sparse  # here: the command line starts without scipy

    pattern = jac != 0.0
    n = jac.shape[1]
    incidence = scipy.sparse.csr_matrix(pattern, dtype=np.float64)
    conflicts = (incidence.T @ incidence).tocsr()  # columns that share a row
    colour = np.full(n, -1)
    for c in range(n):  # first fit, in column order
        taken = colour[conflicts.indices[conflicts.indptr[c] : conflicts.indptr[c + 1]]]
        free = np.ones(taken.size + 1, dtype=bool)
        free[taken[(taken >= 0) & (taken <= taken.size)]] = False
        colour[c] = int(np.argmax(free))
    count = int(colour.max()) + 1
    if count > COLOURED_FRACTION * n:
        return False
    rows, cols = np.nonzero(pattern)
    return ColumnColouring(rows, cols, colour, count)


@lru_cache(maxsize=32)
def outflow_operator(nodes: int, stencil: int, distribution: NodeDistribution) -> Array:
    """d/d eta of the reel's transport while the tether is retrieved (read-only, cached): the forward
    matrix (quadrature.forward_derivative_matrix) of OUTFLOW_STENCIL nodes, of 2 on grids of L = 3, upwind
    for material carried toward the Shuttle, where it leaves the domain: it never takes the Shuttle's value,
    which an outflow boundary must not impose."""
    width = min(OUTFLOW_STENCIL if stencil > 3 else 2, nodes)
    d = forward_derivative_matrix(node_positions(nodes, distribution), width)
    d.setflags(write=False)
    return d


@lru_cache(maxsize=32)
def grid_operators(nodes: int, stencil: int, distribution: NodeDistribution) -> tuple[Array, Array, Array]:
    """s0, the DQ derivative matrix D and the cumulative integration matrix C (read-only, cached)."""
    s0 = node_positions(nodes, distribution)
    operators = (s0, derivative_matrix(s0, stencil), cumulative_integration_matrix(s0, stencil))
    for a in operators:
        a.setflags(write=False)
    return operators


@dataclass
class TetherModel:
    """Eqs. (14)-(18) with boundary conditions (5) and (17), discretized by differential quadrature.

    backend: "numpy" evaluates everything with the vectorized reference; "compiled" evaluates a
    single real state with the compiled twin of `kernels` (an error where it is unavailable);
    "auto" uses it where available.  Batches and complex states (the Jacobian) are numpy always.
    The tension is never negative (slack_ramp): a slack tether carries none.
    """

    parameters: TetherParameters = field(default_factory=TetherParameters)
    discretization: Discretization = field(default_factory=Discretization)
    options: ModelOptions = field(default_factory=ModelOptions)
    #: None: the profile options.atmosphere describes (built here); an explicit one takes precedence.
    atmosphere: Atmosphere | None = None
    backend: Backend = "auto"
    #: True: the tension ramps to zero instead of turning negative (slack_ramp); False: the linear law
    #: for either sign, which the equilibrium's Newton iterates use (they pass through compressed states).
    allow_slack: bool = True
    #: None: a fixed length.  A law: the tether is reeled at the Shuttle (core.reel), on the fixed domain
    #: eta = s0 / l(t) in [0, 1]; the state gains (lambda, lambda-dot) = (l/l0, l-dot/(omega l0)) at its end.
    reel: ReelLaw | None = None

    def __post_init__(self) -> None:
        d = self.discretization
        if self.atmosphere is None:
            self.atmosphere = self.options.atmosphere.build()
        self.products: CharacteristicProducts = self.parameters.products()
        operators = grid_operators(d.nodes, d.stencil_size, d.distribution)
        self.s0, self.derivative_matrix, self.cumulative_matrix = operators
        if self.options.massless_tether:
            self.moving_nodes = 1
            self._d_free = self._d_interior = np.zeros((0, 0))
        else:
            self.moving_nodes = d.nodes - 1
            self._d_free = self.derivative_matrix[:, 1:]  # node 1 is fixed at the origin
            self._d_interior = self.derivative_matrix[1:-1]
        self._s0_free = self.s0[-self.moving_nodes :]
        reeled = self.reel is not None
        self._outflow_rows = outflow_operator(d.nodes, d.stencil_size, d.distribution)[1:] if reeled else None
        self.quadrature_weights = self.cumulative_matrix[-1]
        if self.options.massless_tether:
            self.node_masses = np.array([1.0 / self.products.Pi_M])
        else:
            if self.options.reading == "consistent" and (d.stencil_size != d.nodes or d.distribution != "chebyshev"):
                raise ValueError(
                    "discretization: the consistent reading is discretized in weak form, which needs "
                    "the global stencil (L = N) on chebyshev nodes (local stencils decouple odd and even "
                    "nodes there, and uniform global weights are not positive)"
                )
            self.node_masses = self.quadrature_weights[1:].copy()
            self.node_masses[-1] += 1.0 / self.products.Pi_M
        self.layout = StateLayout(self.moving_nodes, self.options.planar)
        self.state_size = self.layout.size + (REEL_STATES if self.reel is not None else 0)
        pi = self.products
        p = self.parameters
        self.tether_drag_coefficient = pi.Pi_A if self.options.tether_aerodynamics else 0.0
        self.tip_drag_coefficient = (
            p.sea_level_density_kg_m3
            * p.subsatellite_drag_coefficient
            * p.subsatellite_area_m2
            / (2 * p.linear_density_kg_m)
            if self.options.subsatellite_aerodynamics
            else 0.0
        )  # Pi_A Pi_C, kept finite when C_d = 0
        self.damping_coefficient = pi.Pi_d if self.options.damping else 0.0
        self.slack_width = pi.Pi_S * SLACK_STRAIN_WIDTH if self.allow_slack else 0.0  # tension units; 0: no ramp
        self._colouring: ColumnColouring | bool | None = None  # found on the first Jacobian
        self.scaled_reel = self._check_reel()
        self.compiled_rhs = self._compile()

    def _check_reel(self) -> ScaledReel | None:
        """The reel law in the model's units; the reel covers the paper's reading (collocation) and the
        massless tether, without damping (the strain rate of a moving material grid is not formed)."""
        if self.reel is None:
            return None
        if not self.options.massless_tether and self.options.reading != "paper":
            raise ValueError("reel: the reeled model is the paper's reading (collocation) or the massless tether; "
                             "the consistent reading's weak form has no moving-domain form here")  # fmt: skip
        if self.damping_coefficient:
            raise ValueError("reel: a reeled tether takes no damping (damping_kg_s = 0 or the damping option off)")
        p = self.parameters
        return self.reel.scaled(p.length_m, p.orbit_rate_rad_s, p.linear_density_kg_m)

    def _compile(self) -> kernels.CompiledRhs | None:
        if self.backend not in ("auto", "numpy", "compiled"):
            raise ValueError(f"backend: unknown '{self.backend}' (auto, numpy or compiled)")
        if self.backend == "numpy":
            return None
        compiled = kernels.compile_rhs(self)
        if self.backend == "compiled" and compiled is None:
            reason = "numba is not installed" if not kernels.AVAILABLE else "not covered, or not compiled, here"
            raise ValueError(f"backend: no compiled right-hand side ({reason}); use 'numpy' or 'auto'")
        return compiled

    # ------------------------------------------------------------------ state layout
    def split(self, state: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(x, y, z, u, v, w) of the moving nodes, each (N-1,) or (N-1, k); z = w = 0 in the planar model."""
        blocks = self.layout.split(state)
        if not self.options.planar:
            return blocks  # type: ignore[return-value]
        x, y, u, v = blocks
        return x, y, np.zeros_like(x), u, v, np.zeros_like(u)

    def node_coordinates(self, state: Array) -> tuple[Array, Array, Array]:
        """x, y, z at all N nodes (node 1 included; z = 0 in the planar model); a massless tether is
        drawn straight."""
        x, y, z, _, _, _ = self.split(np.asarray(state))
        if self.options.massless_tether:
            return self.s0 * x[0], self.s0 * y[0], self.s0 * z[0]
        zero = np.zeros((1, *x.shape[1:]), dtype=x.dtype)
        return np.concatenate((zero, x)), np.concatenate((zero, y)), np.concatenate((zero, z))

    def _positions_velocities(self, state: Array) -> tuple[list[Array], list[Array]]:
        """([x, y(, z)], [u, v(, w)]): the model's own components (no z in the planar model)."""
        blocks = self.layout.split(state)
        d = self.layout.dimensions
        return list(blocks[:d]), list(blocks[d:])

    # ------------------------------------------------------------------ physics: the tether's force
    def density(self, x: Array) -> Array:
        """rho~ = g[Pi_l (1 - 1/Pi_R) - x~], eq. (16c): density over the sea-level reference."""
        p = self.parameters
        altitude_m = p.altitude_m - x * p.length_m
        return self.atmosphere.density(altitude_m) / p.sea_level_density_kg_m3

    def _tension_field(self, state: Array) -> tuple[Array, Array, Array, list[Array]]:
        """eps and 1 + eps (eq. 18), tau~ (eqs. 4, 14) and the components of dr/ds0 at all N nodes.

        tau~ = ramp(Pi_S eps + Pi_d e), the slack ramp of the constitutive tension (never negative),
        with e = eps-dot for the Kelvin-Voigt damping and e = s-dot = int_0^s0 eps-dot ds0 for the
        paper's (eq. 4, the dot lost in print).
        """
        strain, stretch, constitutive, tangent = self._constitutive_field(state)
        tension = slack_ramp(constitutive, self.slack_width) if self.slack_width else constitutive
        return strain, stretch, tension, tangent

    def _constitutive_field(self, state: Array) -> tuple[Array, Array, Array, list[Array]]:
        """eps, 1 + eps, Pi_S eps + Pi_d e (before the slack ramp), [dx/ds0, dy/ds0(, dz/ds0)] at all
        N nodes; the stretch from the 3-D arc length |dr/ds0|."""
        positions, velocities = self._positions_velocities(state)
        x = positions[0]
        # dx/ds0 = 1 + D(x - s0): the strain is formed from the displacement off the unstretched
        # vertical, so round-off in eps is relative to eps rather than to 1.
        s0 = self._s0_free.reshape(self._s0_free.shape + (1,) * (x.ndim - 1))
        if self.reel is None:
            dxs = self._d_free @ (x - s0)
            tangent = [1.0 + dxs] + [self._d_free @ c for c in positions[1:]]
        else:  # on eta = s0 / l: d/ds0 = (1/lambda) d/d eta, the displacement off the vertical lambda eta
            length = state[-REEL_STATES]
            dxs = (self._d_free @ (x - length * s0)) / length
            tangent = [1.0 + dxs] + [(self._d_free @ c) / length for c in positions[1:]]
        square = tangent[0] * tangent[0] + tangent[1] * tangent[1]
        transverse = tangent[1] * tangent[1]
        for c in tangent[2:]:  # dz/ds0
            square = square + c * c
            transverse = transverse + c * c
        stretch = np.sqrt(square)
        strain = (dxs * (2.0 + dxs) + transverse) / (stretch + 1.0)
        tension = self.products.Pi_S * strain
        if self.damping_coefficient:
            rate = self._strain_rate(tangent, stretch, velocities)
            if self.options.damping_model == "paper":
                rate = self.cumulative_matrix @ rate
            tension = tension + self.damping_coefficient * rate
        return strain, stretch, tension, tangent

    def _strain_rate(self, tangent: list[Array], stretch: Array, velocities: list[Array]) -> Array:
        """d eps / dt = (dr/ds0 . dr-dot/ds0) / |dr/ds0| at all N nodes."""
        rate = tangent[0] * (self._d_free @ velocities[0]) + tangent[1] * (self._d_free @ velocities[1])
        for t, c in zip(tangent[2:], velocities[2:], strict=True):
            rate = rate + t * (self._d_free @ c)
        return rate / stretch

    # ------------------------------------------------------------------ physics: the rotating frame
    @staticmethod
    def _frame_accelerations(positions: list[Array], velocities: list[Array]) -> list[Array]:
        """Gravity gradient and Coriolis per unit mass, eqs. (14)-(15): (2v + 3x, -2u[, -z]); out of
        the plane of a circular orbit the gradient pulls back (-z) and Coriolis has no part."""
        accelerations = [2.0 * velocities[1] + 3.0 * positions[0], -2.0 * velocities[0]]
        if len(positions) > 2:
            accelerations.append(-positions[2])
        return accelerations

    # ------------------------------------------------------------------ physics: aerodynamics
    def _relative_wind(self, x: Array, v: Array) -> Array:
        """v~ - Pi_omega (Pi_l - x~): along-track velocity relative to the co-rotating air (eq. 9); the
        air has no out-of-plane velocity (equatorial orbit), so the out-of-plane relative wind is w~."""
        return v - self.products.Pi_omega * (self.products.Pi_l - x)

    def _tether_drag(self, x: Array, velocities: list[Array], tangent: list[Array], density: Array) -> list[Array]:
        """The tether's drag per unit length, (Y~[, Z~]) (X~ = 0, C_x = 0 as in eq. 13).

        tangent: the tether's direction (unit, or dr/ds0 for drag per unit length times 1 + eps).  The
        drag acts along the horizontal relative wind W = (v~ - Pi_omega (Pi_l - x~), w~), its
        coefficient C_d sin(theta), theta the angle between W and the tangent t:
        -Pi_A rho~ V~ (|t x W| / |W|) W, V~ the full relative speed (eq. 16a).  In the plane
        (z = w = 0) |t x W| / |W| = |dx/ds| and this is eq. (16a), C_y = C_d dx/ds, exactly.
        """
        u, v = velocities[0], velocities[1]
        wind = self._relative_wind(x, v)
        if len(velocities) == 2:
            speed = np.sqrt(wind * wind + u * u)
            return [-self.tether_drag_coefficient * tangent[0] * density * speed * wind]
        w = velocities[2]
        tx, ty, tz = tangent
        horizontal = wind * wind + w * w
        speed = np.sqrt(horizontal + u * u)
        cross = ty * w - tz * wind
        sine = np.sqrt((cross * cross + tx * tx * horizontal) / horizontal)  # |t x W| / |W|
        k = -self.tether_drag_coefficient * sine * density * speed
        return [k * wind, k * w]

    def _tip_drag(self, velocities: list[Array], x: Array, density: Array | None) -> list[Array | float]:
        """X~_l, Y~_l(, Z~_l) of eq. (17): -Pi_A Pi_C rho~_l V~_l V~_l-vector, the full relative velocity
        (u~_l, v~_l - Pi_omega (Pi_l - x~_l)[, w~_l]); density: rho~ at the moving nodes."""
        if not self.tip_drag_coefficient:
            return [0.0] * len(velocities)
        relative = [velocities[0][-1], self._relative_wind(x[-1], velocities[1][-1])]
        relative += [c[-1] for c in velocities[2:]]
        square = relative[1] * relative[1] + relative[0] * relative[0]
        for c in relative[2:]:
            square = square + c * c
        k = self.tip_drag_coefficient * density[-1] * np.sqrt(square)
        return [-k * c for c in relative]

    # ------------------------------------------------------------------ right-hand side
    def rhs(self, t: float, state: Array) -> Array:
        """d xi / dt, eqs. (14)-(17); autonomous (t is accepted for solver interfaces)."""
        compiled = self.compiled_rhs
        if compiled is not None and isinstance(state, np.ndarray) and state.dtype == np.float64 and state.ndim == 1:
            return compiled.function(compiled.data, state)
        if self.reel is not None:
            return self._rhs_reeled(state)
        if self.options.massless_tether:
            return self._rhs_massless(state)
        if self.options.reading == "paper":
            return self._rhs_collocation(state)
        return self._rhs_weak(state)

    def _rhs_collocation(self, state: Array) -> Array:
        """The paper's reading, collocated at the nodes (section III): eqs. (14)-(15) at nodes
        2..N-1 with d/ds = (1 + eps)^-1 d/ds0, the free-end condition (17) at node N."""
        pi = self.products
        positions, velocities = self._positions_velocities(state)
        x = positions[0]
        _, stretch, tension, tangent = self._tension_field(state)
        flux = [tension * c / stretch for c in tangent]  # tau dr/ds
        accelerations = self._frame_accelerations(positions, velocities)
        for a, f in zip(accelerations, flux, strict=True):
            a[:-1] += (self._d_interior @ f) / stretch[1:-1]
        density = self.density(x) if self.tether_drag_coefficient or self.tip_drag_coefficient else None
        if self.tether_drag_coefficient:
            interior = [c[:-1] for c in velocities]
            direction = [c[1:-1] / stretch[1:-1] for c in tangent]
            drags = self._tether_drag(x[:-1], interior, direction, density[:-1])
            for a, drag in zip(accelerations[1:], drags, strict=True):  # no drag along x (C_x = 0)
                a[:-1] += drag
        tip = self._tip_drag(velocities, x, density)
        for a, drag, f in zip(accelerations, tip, flux, strict=True):
            a[-1] += pi.Pi_M * (drag - f[-1])
        return np.concatenate((*velocities, *accelerations))

    def _rhs_weak(self, state: Array) -> Array:
        """The consistent reading in the weak (variational) form of the same quadrature.

        With node masses M_i = w_i (and w_N + 1/Pi_M at the subsatellite), the elastic force on
        node i is -(D^T W tau dr/ds)_i, the gradient of the discrete strain energy
        sum_k w_k Pi_S eps_k^2 / 2; the free-end condition (17) is its boundary term.  The
        discrete system is then Lagrangian: without drag and damping it conserves its Jacobi
        integral exactly and its linearization has a purely imaginary spectrum.
        """
        positions, velocities = self._positions_velocities(state)
        x = positions[0]
        _, stretch, tension, tangent = self._tension_field(state)
        w = self.quadrature_weights
        w = w.reshape(w.shape + (1,) * (x.ndim - 1))
        forces = [-(self._d_free.T @ (w * tension * c / stretch)) for c in tangent]
        density = self.density(x) if self.tether_drag_coefficient or self.tip_drag_coefficient else None
        if self.tether_drag_coefficient:  # drag per unit current length x (1 + eps)
            moving = [c[1:] for c in tangent]
            for f, drag in zip(forces[1:], self._tether_drag(x, velocities, moving, density), strict=True):
                f += w[1:] * drag
        for f, drag in zip(forces, self._tip_drag(velocities, x, density), strict=True):
            f[-1] += drag
        mass = self.node_masses.reshape(self.node_masses.shape + (1,) * (x.ndim - 1))
        accelerations = self._frame_accelerations(positions, velocities)
        return np.concatenate((*velocities, *(a + f / mass for a, f in zip(accelerations, forces, strict=True))))

    def _rhs_massless(self, state: Array) -> Array:
        """Fig. 6 case 1: straight massless spring-dashpot, tau = ramp(EA (|r_l|/l0 - 1) + c d|r_l|/dt)
        (both damping models coincide on a uniformly strained tether: s-dot = eps-dot at the end)."""
        positions, velocities = self._positions_velocities(state)
        x = positions[0]
        length = self._massless_length(positions)
        pi = self.products
        tension_over_mass = pi.Pi_M * self._massless_tension(positions, velocities, length)  # tau/(M omega^2 l0)
        tip = self._tip_drag(velocities, x, self.density(x) if self.tip_drag_coefficient else None)
        accelerations = [
            a + pi.Pi_M * drag - tension_over_mass * c / length
            for a, drag, c in zip(self._frame_accelerations(positions, velocities), tip, positions, strict=True)
        ]
        return np.concatenate((*velocities, *accelerations))

    # ------------------------------------------------------------------ physics: the reel's transport
    def _rhs_reeled(self, state: Array) -> Array:
        """The tether reeled at the Shuttle on the fixed domain eta = s0 / l(t) in [0, 1].

        The state's velocities are the material velocities V (of the tether's material in the rotating
        frame).  A material point keeps its distance l - s0 from the subsatellite, so it moves on the grid
        at d eta/dt = (1 - eta) l-dot / l, and the node values change by the material rates less this
        transport: dR/dt = V - (1 - eta)(l-dot/l) dR/d eta, dV/dt = A - (1 - eta)(l-dot/l) dV/d eta, A the
        collocated accelerations of eqs. (14)-(17) with d/ds0 = (1/lambda) d/d eta.  Material leaves the
        reel at V_1 = l-dot dr/ds0 (r_1 = 0 at the Shuttle); the subsatellite (eta = 1) has no transport.
        The reel law gives lambda'' from (lambda, lambda-dot, tau~_1).  A massless tether is a spring of
        unstretched length lambda: tau~ = Pi_S (|r_l| / lambda - 1).
        """
        length, rate = state[-REEL_STATES], state[-1]
        positions, velocities = self._positions_velocities(state)
        x = positions[0]
        pi = self.products
        if self.options.massless_tether:
            distance = self._massless_length(positions)
            tension = self._massless_tension(positions, velocities, distance, unstretched=length)
            tip = self._tip_drag(velocities, x, self.density(x) if self.tip_drag_coefficient else None)
            frame = self._frame_accelerations(positions, velocities)
            accelerations = [a + pi.Pi_M * drag - pi.Pi_M * tension * c / distance
                             for a, drag, c in zip(frame, tip, positions, strict=True)]  # fmt: skip
            position_rates = velocities
        else:
            _, stretch, tension, tangent = self._tension_field(state)
            flux = [tension * c / stretch for c in tangent]  # tau dr/ds
            accelerations = self._frame_accelerations(positions, velocities)
            for a, f in zip(accelerations, flux, strict=True):
                a[:-1] += (self._d_interior @ f) / (stretch[1:-1] * length)
            density = self.density(x) if self.tether_drag_coefficient or self.tip_drag_coefficient else None
            if self.tether_drag_coefficient:
                interior = [c[:-1] for c in velocities]
                direction = [c[1:-1] / stretch[1:-1] for c in tangent]
                for a, drag in zip(accelerations[1:], self._tether_drag(x[:-1], interior, direction, density[:-1]),
                                   strict=True):  # fmt: skip
                    a[:-1] += drag
            for a, drag, f in zip(accelerations, self._tip_drag(velocities, x, density), flux, strict=True):
                a[-1] += pi.Pi_M * (drag - f[-1])
            column = (x.ndim - 1) * (1,)
            convect = (1.0 - self._s0_free).reshape(self._s0_free.shape + column) * (rate / length)
            # d/d eta at the moving nodes, over all N nodes: the collocation's while paying out (inflow at the
            # Shuttle, whose material velocity it takes), the upwind outflow operator while retrieving
            retrieving = np.real(rate) < 0.0
            rows, outflow = self.derivative_matrix[1:], self._outflow_rows

            def carried(c: Array, shuttle: Array | float = 0.0) -> Array:
                inflow = rows[:, 1:] @ c + rows[:, :1].reshape(rows[:, 0].shape + column) * shuttle
                return np.where(retrieving, outflow[:, 1:] @ c + outflow[:, :1].reshape(inflow.shape[:1] + column)
                                * shuttle, inflow)  # fmt: skip

            position_rates = [v - convect * carried(c) for v, c in zip(velocities, positions, strict=True)]
            accelerations = [a - convect * carried(v, rate * t[0])
                             for a, v, t in zip(accelerations, velocities, tangent, strict=True)]  # fmt: skip
            tension = tension[:1]
        reel = self.scaled_reel.acceleration_of(length, rate, tension[0])
        return np.concatenate((*position_rates, *accelerations, np.asarray(rate)[None], np.asarray(reel)[None]))

    def _reel_length(self, state: Array) -> Array | None:
        """lambda of a reeled state (or batch), None at a fixed length."""
        return state[-REEL_STATES] if self.reel is not None else None

    def unstretched_length(self, state: Array) -> float:
        """l / l0, the reel's lambda (1 at a fixed length)."""
        return float(np.real(state[-REEL_STATES])) if self.reel is not None else 1.0

    def reel_rate(self, state: Array) -> float:
        """l-dot / (omega l0), the reel's lambda-dot (0 at a fixed length)."""
        return float(np.real(state[-1])) if self.reel is not None else 0.0

    def reel_power(self, state: Array) -> float:
        """dH/d(omega t) of a reeled tether without drag or damping (units m omega^2 l0^3): the reel's work on the
        tether, -tau~_1 (1 + eps_1) l-dot at the material velocity V_1 = l-dot dr/ds0 it leaves with, plus the
        Jacobi integral the material brings, (|V_1|^2/2 + Pi_S eps_1^2/2) l-dot (r_1 = 0: no potential); the
        massless tether brings no kinetic energy.  It is the rate of `jacobi_integral` of the consistent
        continuum; the paper's reading and its collocation follow it to O(eps) and the grid's error."""
        if self.reel is None:
            return 0.0
        rate = self.reel_rate(state)
        eps = float(self.strain(state)[0])
        tension = float(self.tension(state)[0])
        energy = self.products.Pi_S * float(slack_potential(np.array(eps), SLACK_STRAIN_WIDTH))
        if not self.options.massless_tether:
            energy += 0.5 * (rate * (1.0 + eps)) ** 2
        return rate * (energy - tension * (1.0 + eps))

    def mass(self, state: Array) -> float:
        """The deployed mass, units m l0: int_0^lambda ds0 (the quadrature's) + 1/Pi_M, the subsatellite."""
        return self.unstretched_length(state) * float(np.sum(self.quadrature_weights)) + 1.0 / self.products.Pi_M

    def reeled_start(self, fixed_state: Array) -> Array:
        """A reeled model's state from a state of the same model at fixed length (the equilibrium, say):
        lambda = 1 and the law's initial rate appended, and the material moving with it, V += l-dot dr/ds0
        (a straight tether pays out as a whole)."""
        if self.reel is None:
            raise ValueError("reel: the model has no reel")
        p = self.parameters
        rate = self.reel.initial_rate_m_s(p.length_m) / (p.orbit_rate_rad_s * p.length_m)
        state = np.concatenate((np.asarray(fixed_state, dtype=float), [1.0, 0.0]))
        positions, velocities = self._positions_velocities(state)
        if self.options.massless_tether:
            tangents = positions  # dr/ds0 = r_l / lambda, lambda = 1
        else:
            tangents = [c[1:] for c in self._constitutive_field(state)[3]]
        for v, t in zip(velocities, tangents, strict=True):
            v += rate * t
        state[-1] = rate
        return state

    @staticmethod
    def _massless_length(positions: list[Array]) -> Array:
        """|r_l| / l0 of the massless tether."""
        square = positions[0] * positions[0] + positions[1] * positions[1]
        for c in positions[2:]:
            square = square + c * c
        return np.sqrt(square)

    def _massless_tension(self, positions: list[Array], velocities: list[Array], length: Array,
                          ramp: bool = True, unstretched: Array | None = None) -> Array:  # fmt: skip
        """tau~ of the massless tether (ramp=False: before the slack ramp); unstretched: the reel's lambda."""
        tau = self.products.Pi_S * (length - 1.0 if unstretched is None else length / unstretched - 1.0)
        if self.damping_coefficient:
            rate = positions[0] * velocities[0] + positions[1] * velocities[1]
            for c, r in zip(positions[2:], velocities[2:], strict=True):
                rate = rate + c * r
            tau = tau + self.damping_coefficient * rate / length
        return slack_ramp(tau, self.slack_width) if ramp and self.slack_width else tau

    # ------------------------------------------------------------------ derivatives
    def jacobian(self, state: Array, positions_only: bool = False) -> Array:
        """Exact d rhs / d xi by complex step (every operation of rhs is analytic); positions_only: its
        columns of the positions only (what Newton on the equilibrium needs).

        Columns that share no row are grouped (greedy colouring of the sparsity pattern, found once per
        model at a generic state), and one complex evaluation per group recovers them all: local
        stencils need a few groups, a global stencil one per position column and a few for the
        velocity columns (drag and Coriolis act on a node's own velocity).
        """
        columns = self.layout.position_slice.stop if positions_only else self.state_size
        d = self.discretization
        # a global stencil couples every position to every node: its position columns take one colour each
        if (positions_only and d.stencil_size == d.nodes) or self.jacobian_pattern() is None:
            return self._dense_jacobian(state, columns)
        seeds, target, source = self._colouring.seeding(columns)
        batch = np.asarray(state, dtype=complex)[:, None] + 1j * COMPLEX_STEP * seeds
        compressed = np.imag(self.rhs(0.0, batch)).ravel()
        jac = np.zeros(self.state_size * columns)
        jac[target] = compressed[source] / COMPLEX_STEP
        return jac.reshape(self.state_size, columns)

    def jacobian_pattern(self) -> tuple[Array, Array, Array, int] | None:
        """(rows, cols, colour of each column, number of colours) of the Jacobian's non-zeros, the column
        colouring `jacobian` evaluates it by; None where it is dense (global stencils)."""
        if self._colouring is None:
            key = self._sparsity_key()
            with _COLOURINGS_LOCK:
                colouring = _COLOURINGS.get(key)
            if colouring is None:
                generic = self._generic_state()
                # a slack node would hide its tension's couplings: dense columns then, always exact
                slack = np.any(self.slack_nodes(generic))
                colouring = False if slack else _column_colouring(self._dense_jacobian(generic))
                with _COLOURINGS_LOCK:
                    if len(_COLOURINGS) >= MAX_COLOURINGS:
                        _COLOURINGS.pop(next(iter(_COLOURINGS)))
                    _COLOURINGS[key] = colouring
            self._colouring = colouring
        return None if self._colouring is False else self._colouring.pattern

    def _sparsity_key(self) -> tuple:
        """What the Jacobian's sparsity pattern depends on: the grid and which terms are present."""
        d, o = self.discretization, self.options
        active = (self.tether_drag_coefficient != 0, self.tip_drag_coefficient != 0, self.damping_coefficient != 0)
        return (d.nodes, d.stencil_size, d.distribution, o.reading, o.damping_model, o.massless_tether, o.planar,
                active, None if self.reel is None else self.reel.kind)  # fmt: skip

    def _dense_jacobian(self, state: Array, columns: int | None = None) -> Array:
        """The first `columns` columns (default all) of the Jacobian, one complex evaluation each."""
        n = self.state_size
        batch = np.asarray(state, dtype=complex)[:, None] + 1j * COMPLEX_STEP * np.eye(n, columns)
        return np.imag(self.rhs(0.0, batch)) / COMPLEX_STEP

    def _generic_state(self) -> Array:
        """A state with no accidental zeros (a straight tether at rest hides the y and z couplings), taut
        everywhere: the disturbance is far below the strain of the 1 % stretch, which a slack node, whose
        tension is a constant zero, would hide (the strain it makes is bounded by its size times |D|_inf,
        some 10^4 for a global stencil of 100 nodes)."""
        rng = np.random.default_rng(0)
        n = self.moving_nodes
        size = min(1e-6, 1e-5 / max(1.0, float(np.max(np.sum(np.abs(self.derivative_matrix), axis=1)))))
        state = size * rng.standard_normal(self.state_size)
        state[:n] += self._s0_free * 1.01
        if self.reel is not None:
            state[-REEL_STATES:] += (1.0, 1e-3)
        return state

    # ------------------------------------------------------------------ outputs
    def tension(self, state: Array) -> Array:
        """tau~ at all N nodes (dimensionless, units m omega^2 l0^2), never negative."""
        if self.options.massless_tether:
            positions, velocities = self._positions_velocities(state)
            length = self._massless_length(positions)
            tau = self._massless_tension(positions, velocities, length, unstretched=self._reel_length(state))
            return np.full(self.s0.shape, tau[0])
        return self._tension_field(state)[2]

    def slack_nodes(self, state: Array) -> NDArray[np.bool_]:
        """True at the nodes where the constitutive tension Pi_S eps + damping is <= 0 (the tether would
        push there; its tension is held at zero by the slack ramp)."""
        if self.options.massless_tether:
            positions, velocities = self._positions_velocities(state)
            length = self._massless_length(positions)
            tau = self._massless_tension(positions, velocities, length, ramp=False,
                                         unstretched=self._reel_length(state))[0]  # fmt: skip
            return np.full(self.s0.shape, bool(tau <= 0.0))
        return self._constitutive_field(state)[2] <= 0.0

    def strain(self, state: Array) -> Array:
        """eps at all N nodes, eq. (18)."""
        if self.options.massless_tether:
            positions, _ = self._positions_velocities(state)
            return np.full(self.s0.shape, self._massless_length(positions)[0] / self.unstretched_length(state) - 1.0)
        return self._constitutive_field(state)[0]

    def strain_rate(self, state: Array) -> Array:
        """d eps / dt at all N nodes (units omega), what the Kelvin-Voigt damping acts on."""
        positions, velocities = self._positions_velocities(np.asarray(state))
        if self.options.massless_tether:
            length = self._massless_length(positions)
            rate = sum(c * r for c, r in zip(positions, velocities, strict=True))
            return np.full(self.s0.shape, (rate / length)[0])
        _, stretch, _, tangent = self._constitutive_field(state)
        return self._strain_rate(tangent, stretch, velocities)

    def stretched_length(self, state: Array) -> float:
        """l/l0 = int (1 + eps) ds0, eq. (3) at the free end."""
        if self.options.massless_tether:
            positions, _ = self._positions_velocities(state)
            return float(self._massless_length(positions)[0])
        return float(self.quadrature_weights @ (1.0 + self.strain(state))) * self.unstretched_length(state)

    def jacobi_integral(self, state: Array) -> float:
        """Jacobi integral of the consistent reading (units m omega^2 l0^3).

        H = int [|r-dot|^2/2 - 3x^2/2 + z^2/2 + Pi_S eps^2/2] ds0 + [|r-dot_l|^2/2 - 3x_l^2/2 + z_l^2/2] / Pi_M
        (the z^2/2 of the out-of-plane gravity gradient absent in the planar model), conserved without
        drag and damping; Pi_S eps^2/2 is the slack ramp's potential (the same where taut, constant
        where slack).  With Kelvin-Voigt damping and no drag it decreases at the rate
        int Pi_d eps-dot^2 ds0 (the quadrature's, exactly, in the weak form).
        """
        positions, velocities = self._positions_velocities(np.asarray(state))
        x, u, v = positions[0], velocities[0], velocities[1]
        pi = self.products
        density = 0.5 * (u * u + v * v) - 1.5 * x * x
        tip = 0.5 * (u[-1] ** 2 + v[-1] ** 2) - 1.5 * x[-1] ** 2
        if not self.options.planar:  # out of plane: kinetic w^2/2, gravity-gradient potential z^2/2
            z, w = positions[2], velocities[2]
            density = density + 0.5 * (w * w + z * z)
            tip = tip + 0.5 * (w[-1] ** 2 + z[-1] ** 2)
        tip = tip / pi.Pi_M
        length = self.unstretched_length(state)
        if self.options.massless_tether:
            stretch = self._massless_length(positions)[0] / length
            return float(tip + pi.Pi_S * length * slack_potential(stretch - 1.0, SLACK_STRAIN_WIDTH))
        eps = self.strain(state)
        weights = self.quadrature_weights
        energy = weights[1:] @ density + pi.Pi_S * (weights @ slack_potential(eps, SLACK_STRAIN_WIDTH))
        if self.reel is None:
            return float(energy + tip)
        exit_speed = self.reel_rate(state) * (1.0 + eps[0])  # the material leaving the reel, r_1 = 0
        return float(length * (energy + weights[0] * 0.5 * exit_speed**2) + tip)
