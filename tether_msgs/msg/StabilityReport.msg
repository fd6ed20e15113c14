# Stability of the equilibrium of a configuration: the eigenvalues of the linearization about it.

# The verdict's values.
# No mode grows faster than 1e-9 omega.
uint8 VERDICT_STABLE=0
# A mode that the grid resolves grows.
uint8 VERDICT_UNSTABLE=1
# A mode grows that the grid does not resolve, or the sign of a mode's real part is not settled.
uint8 VERDICT_UNRESOLVED=2

# stamp = simulation time (or wall-clock time when no simulation runs) at which the report was made;
# frame_id = the orbital frame.
std_msgs/Header header

# True only when verdict is VERDICT_STABLE.
bool stable
# Real part of each eigenvalue (growth rate; positive = unstable), 1/s.
float64[] real_1_s
# Imaginary part of each eigenvalue (angular frequency; same length as real_1_s), rad/s.
float64[] imag_rad_s
# Kind of each mode (same length as real_1_s): "pendular" | "longitudinal" | "transverse".
string[] kinds

# Equilibrium position of the subsatellite along x (down the local vertical), m.
float64 x_l_m
# Equilibrium position of the subsatellite along y (opposite to the orbital velocity; positive = trailing), m.
float64 y_l_m
# Equilibrium tension at the Shuttle, N.
float64 tension_shuttle_n
# Equilibrium tension at the subsatellite, N.
float64 tension_subsatellite_n

# The configuration analysed (its nodes as asked: the grid analysed has `nodes` below).
TetherConfig config
# Wall-clock time the analysis took (equilibrium and eigenvalues), s.
float64 compute_time_s

# Plane of each mode's motion (same length as real_1_s): "in" (in the orbit plane, x and y) | "out"
# (along the orbit normal z), the linearization about an in-plane equilibrium coupling neither to the
# other. Appended after the fields of the planar version, whose CDR layout is unchanged.
string[] planes

# The verdict (VERDICT_*). This field and those below are appended after the fields of the version without
# a verdict, whose CDR layout is unchanged.
uint8 verdict
# What decided the verdict, in words.
string reason
# N, the nodes of the grid analysed (under --nodes auto, the first N whose verdict is resolved).
uint32 nodes
# Whether each mode is resolved (same length as real_1_s): the grid with 3/4 the nodes has it, its real
# part within 5 %.
bool[] resolved
# Largest real part over the modes that are not resolved, 1/s (-inf if every mode is).
float64 max_real_unresolved_1_s
