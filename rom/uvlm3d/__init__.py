"""Three-dimensional unsteady ring-vortex lattice (UVLM) on the deforming modal wing.

**Experimental.** Validated (``tests/test_uvlm3d.py``, VALIDATION.md): the steady lift slope of
rectangles AR 1-20 (an independent horseshoe lattice, Helmbold), the near-field induced drag
against the Trefftz-plane drag of the same span loading, the impulsively started high-aspect-ratio
wing's mid-span section against Wagner and the 2D solver, the impulsively started AR 8 rectangle
against Katz & Plotkin's own Program 16 (within 0.6 % from one chord of travel), its harmonic
plunge against Theodorsen (within 2 %; the 2D solver 1.3 %), Kelvin's theorem, the added mass
against a finite-difference linearisation of the lattice step, the coupled loads (replay, power,
the implicit added mass's work), the hover force history of the paper's rigid wing (smooth over
three wingbeats at 20 x 10 panels and 72 steps; the second wingbeat's mean lift and peak F_z within
0.5 % from 72 to 144 steps). Open (VALIDATION.md): the first wingbeat's mean lift gains about 2 %
per halving of the step; once the wing has met its own wake (third wingbeat) mean lift moves by up
to 7 % with the step (the wake encounter is sensitive to any small change); the span efficiency of
coarse lattices is above 1; the peak normal force in hover is 7-8 % above PteraSoftware 5.1's, mean
lift within 3 % (``scripts/peers/peer_pterasoftware.py``; ``scripts/peers/peer_pterasoftware_budget.py``
takes the difference apart with the vortex-core options below). :func:`.model.prepare` logs a
warning once its inputs are checked.

Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., Sec. 13.12, on the actual planform and the
deformed mid-surface of a :class:`modal.ModalModel`, in the wing frame (x chordwise from the
leading edge, y spanwise from the root, z the plate normal; origin O fixed in the inertial frame).

**Lattice** (:mod:`.lattice`). ``chordwise_panels`` x ``spanwise_panels`` panels between equally
spaced spanwise stations (root to tip of the mesh) and equally spaced chordwise lines between the
leading- and trailing-edge curves (``mesh.chord_sections``). Panel corners deform with W = Σ φ_k q_k
(the modes sampled at the corners once). Ring vortex (i, j) has its leading segment at the quarter
chord of panel (i, j) and its trailing segment at the quarter chord of panel (i + 1, j) (on the
trailing-edge ring line for the last row, step 2 below); the collocation point is the panel's
three-quarter chord at mid-span, the normal n = A1 x A2 / |A1 x A2| of the panel diagonals (K&P
Fig. 12.23). Unique segments are used throughout (a segment shared by two rings carries the
difference of their strengths, :mod:`.segments`), so no segment is evaluated twice.

**Each output step** (:func:`.step.lattice_step`; time t_n, rotation R_n wing -> inertial, Ω, q, q̇):

1. non-penetration at every collocation point,
   (u_kin + v_wake + v_bound) · n = 0 with u_kin = R_nᵀ V_∞ - Ω × r - Ẇ e_z
   (air at rest in the inertial frame plus an optional uniform V_∞ given there; the frame's
   rigid-body velocity Ω × r; the deformation velocity);
2. Kutta condition by shedding: the trailing-edge rings end on the **trailing-edge ring line**, a
   quarter of the step's travel of the trailing edge relative to the air behind it
   (:data:`SHED_FRACTION`, :func:`trailing_edge_ring_line`; K&P Sec. 13.12 recommend 0.2-0.3;
   the 2D solver's ``shed_fraction`` rule, so the high-aspect-ratio mid-span section is the 2D
   solver's). The line follows each trailing-edge corner's own travel: in hover the tip's trailing
   edge travels about 5 panels per step at 72 steps and the root's almost none. The wake's newest
   ring spans that line and where the previous step's line was convected to, and carries the
   trailing-edge ring strengths of the previous step; every ring keeps its strength (Kelvin: each
   ring is closed, so bound plus wake circulation on any spanwise section is conserved exactly,
   checked in the tests; VALIDATION.md compares a newest ring with the strength of the same step);
3. loads (below);
4. **free wake**: every wake corner (and the trailing-edge line, which becomes the newest wake
   line) moves with the local velocity. The wake is stored and convected **in the inertial
   frame**, X <- X + dt (R_n v_ind + V_∞), with v_ind computed in the wing frame from all bound
   and wake segments: convecting in the rotating wing frame with -Ω × r by explicit Euler would
   spiral wake points outwards by (1 + (Ω dt)²)^(1/2) per step (0.4 % per step at 72 steps per
   wingbeat of the paper's kinematics). The convection velocities take **every** segment, bound
   ones included, with the wake's core r_c: with the bound segments' tiny core a wake corner that
   passes within 0.02 mm of one after stroke reversal is kicked by millimetres in one step, and
   the force then jumps (a "sawtooth" in the third wingbeat: step-to-step second difference of
   F_z 1.3 mN at 144 steps, 0.06 mN with the wake's core). Optional truncation by age keeps the
   newest ``wake_length`` rings (closed rings: dropping one leaves Kelvin intact).

**Vortex cores** (:mod:`.biot_savart`; options of :class:`UVLM3DParameters`). The Biot-Savart
kernel (K&P Eq. 10.115) has a **Vatistas n = 2 core** (Vatistas, Kozel & Mih 1991) by default:
for a straight segment r0 = b - a with r1 = p - a, r2 = p - b,

    v = Γ/(4π) (r1 × r2) r0·(r1/|r1| - r2/|r2|) / sqrt(|r1 × r2|⁴ + (r_c |r0|)⁴),

i.e. the singular 1/h² of the perpendicular distance h = |r1 × r2| / |r0| replaced by
1/sqrt(h⁴ + r_c⁴) (the swirl of a line vortex Γ h / (2π sqrt(h⁴ + r_c⁴)), within 0.1 % of the
Lamb-Oseen profile's far field beyond 2 r_c); ``core_law="algebraic"`` is PteraSoftware's
1/(h² + r_c²). ``core_radius`` r_c (a fraction of the mean chord, default 0.2) applies to the free
wake, whose roll-up and passage close to the wing (stroke reversal in hover) it regularises. **Why
0.2**: the discrete wake is a sheet of ring segments spaced by the trailing edge's travel per step
(about 0.24 mean chords at the tip of the paper's wing at 72 steps per wingbeat); a core much
smaller than that spacing lets single segments pass within a core of the collocation points after
stroke reversal, and the normal force then alternates from step to step (paper's rigid wing, 20
chordwise x 10 spanwise panels, 72 steps, two wingbeats: step-to-step second difference 1.1 mN with
r_c = 0.1, 0.08 mN with 0.2 and 0.3; with 144 steps and r_c = 0.05 the peak doubles), while 0.1,
0.2 and 0.3 give peak F_z and mean lift within 2 % of each other (VALIDATION.md has the table).
The bound segments (and the wake's newest line, which lies on the trailing-edge line) take a core
of ``bound_core`` = :data:`BOUND_CORE` = 0.001 mean chords for the velocities on the wing, which
only keeps points on a segment finite (as :mod:`rom.uvlm2d`, where a core on the plate made results
drift with dt). Optionally the wake's cores grow with age as Lamb-Oseen vortices',
r_c² = r_c0² + 4 λ (ν_w + a |Γ|) t_age (``wake_viscosity`` ν_w, ``squire_coefficient`` a,
:func:`.segments.age_cores`), which calms a hovering wing's old wake (VALIDATION.md). The other
options (``bound_core_law``, ``newest_line_core``, ``convection_core``, ``core_age``) give
PteraSoftware 5.1's choices, for the comparison only.

**Loads** (an equivalent force method to K&P's pressure jump, as PteraSoftware's, validated
against the lift slope, the Trefftz-plane drag and Wagner in ``tests/test_uvlm3d.py``): the steady
part is Kutta-Joukowski on every bound segment, F = ρ Γ_s (V × l) with V the air's velocity relative
to the segment at its midpoint (kinematic + all induced), which keeps the leading-edge suction and
so the induced drag and the spanwise force (a normal-pressure-only force would give D = L tan α);
the unsteady part is the pressure term ρ ΔS n dΦ/dt per panel, Φ = (Γ_ij + Γ_{i-1,j}) / 2 the
potential jump averaged over the panel (the same panel-mean rule as :mod:`rom.uvlm2d`, not K&P's
Γ_ij, which over-counts the added mass), second-order backward differences
(:func:`rom.uvlm2d.backward_difference`), applied at the quarter chord. Trailing-edge line
segments carry no force (their net strength is the shed wake vorticity). All three force
components, the moment about O and Q_k = Σ F_z φ_k (:mod:`rom.loads`).

**Coupling** (:mod:`.model`, :mod:`.added_mass`). As the strip model (:mod:`rom.uvlm`): the lattice
is advanced once per output step (``step_load``), with an implicit modal added mass M_a
(:func:`added_mass`, the lattice linearised in q̇ at rest), G = Q + M_a q̈_lag. It is stable down to
an added-mass ratio of 4 (the light-wing test). In hover the whole free wake is chaotic once the
wing meets the wake of its previous wingbeat (a 1e-10 m perturbation grows about 10³ per wingbeat,
rigid wing too), so coupled flights then have no periodic state and rough loads; with
``wake_length`` half a wingbeat (36 rows at 72 steps) they converge to one, and aged wake cores
(``wake_viscosity``) make the whole wake's loads smooth again (VALIDATION.md; a per-step M_a from
the current lattice, or a strongly coupled step, measured no better:
``scripts/studies/uvlm3d_coupling_study.py``). :func:`simulate_wing` drives the lattice with
prescribed motion outside the integrator (:mod:`.standalone`).

**Precision and speed.** The sums are direct, over unique segments, parallel over the targets and
vectorised over the segments. The wake's convection velocities and the velocities that the wake,
but for its newest line, induces on the wing are summed in single precision with reciprocal square
roots (:data:`induced_velocity32`): every such segment has at least the wake's core, so position
rounding (3e-9 m) moves a velocity by about 1e-6 of itself. On the wing this leaves a
non-penetration residual of about 3e-8 of the wing's speed (``tests/test_lattice_vtk.py``) and
moves a periodic coupled flight's forces by 2.5e-7; in the chaotic whole hovering wake it is one
more perturbation that the wake amplifies (VALIDATION.md). The far wake does not cluster for a
treecode: after a wingbeat of hover its segments are 3-10 cm long (the wing's span is 5 cm), so no
cluster of them is small against its distance (BENCHMARKS.md).

numba caches each compiled function by its own source file only, and a cached function holds its
callees' code: after editing any file of this package, delete ``rom/uvlm3d/__pycache__/*.nb?`` and
``rom/__pycache__/*.nb?`` (:mod:`rom.aero`).

Arrays: components last; lattice axes (chordwise i, spanwise j), wake axes (age k, spanwise j).
"""

from .added_mass import added_mass, mean_trailing_edge_offset
from .biot_savart import (FOUR_PI, TINY, induced_velocity, induced_velocity32, induced_velocity32_serial,
                          induced_velocity_serial, normal_influence)
from .lattice import (Lattice, deformed_lattice, load_point_values, planform_lattice, ring_corners,
                      trailing_edge_air_velocity, trailing_edge_ring_line, wing_lattice)
from .model import MODEL, check_time_step, from_config, log, memory_estimate, prepare, wake_rows
from .parameters import (BOUND_CORE, CONVECTION_CORES, CORE_AGES, CORE_LAWS, LAMB_OSEEN, NEWEST_LINE_CORES,
                         SHED_FRACTION, UVLM3DParameters, freestream_direction)
from .segments import age_cores, grid_segments, ring_matrix
from .standalone import WingHistory, simulate_wing, velocity_field
from .step import Lattice3DKernel, Lattice3DState, lattice_step, make_kernel, new_state, uvlm3d_step_load

__all__ = ["BOUND_CORE", "CONVECTION_CORES", "CORE_AGES", "CORE_LAWS", "FOUR_PI", "LAMB_OSEEN", "Lattice",
           "Lattice3DKernel", "Lattice3DState", "MODEL", "NEWEST_LINE_CORES", "SHED_FRACTION", "TINY",
           "UVLM3DParameters", "WingHistory", "added_mass", "age_cores", "check_time_step", "deformed_lattice",
           "freestream_direction", "from_config", "grid_segments", "induced_velocity", "induced_velocity32",
           "induced_velocity32_serial", "induced_velocity_serial", "lattice_step", "load_point_values", "log",
           "make_kernel", "mean_trailing_edge_offset", "memory_estimate", "new_state", "normal_influence",
           "planform_lattice", "prepare", "ring_corners", "ring_matrix", "simulate_wing",
           "trailing_edge_air_velocity", "trailing_edge_ring_line", "uvlm3d_step_load", "velocity_field",
           "wake_rows", "wing_lattice"]
