"""Peer benchmark: the wingdyn case cases/aero-ar4-impulsive.toml run in PteraSoftware.

The case is an impulsive start of a flat, rectangular wing: span 4 m (full span,
modelled without symmetry), chord 1 m, aspect ratio 4, no twist, sweep or dihedral,
4 x 16 uniformly spaced panels, 5 degrees angle of attack, 10 m/s, rho = 1.225,
fixed geometry, free wake, dt = c / (4 U) = 0.025 s, 160 steps (40 chords of travel).

Run with the PteraSoftware 5.1.0 venv:

    /work/venv-pts/bin/python benches/pterasoftware_ar4.py [steps] [--warmup]

`steps` defaults to 160. `--warmup` first solves a 2-step copy of the case so that
Numba's JIT compilation (or cache loading) is not inside the timed run. Only the
solver's run() call is timed. The last line printed is the result summary.
"""

import sys
import time

import pterasoftware as ps

SPAN, CHORD, NC, NS = 4.0, 1.0, 4, 16
ALPHA_DEG, SPEED, RHO = 5.0, 10.0, 1.225
DT = CHORD / (NC * SPEED)  # 0.025 s, as wingdyn's automatic time step


def build_airplane():
    """Builds the flat rectangular wing (as an Airplane) and the operating point."""
    # NACA 0012 only supplies its camber line to the ring-vortex mesh, which is flat.
    airfoil = ps.geometry.airfoil.Airfoil(name="naca0012")
    root = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil,
        num_spanwise_panels=NS,  # all 16 spanwise panels sit between root and tip
        chord=CHORD,
        spanwise_spacing="uniform",
    )
    tip = ps.geometry.wing_cross_section.WingCrossSection(
        airfoil=airfoil,
        num_spanwise_panels=None,
        chord=CHORD,
        Lp_Wcsp_Lpp=(0.0, SPAN, 0.0),  # tip leading edge 4 m outboard of the root's
    )
    # One non-symmetric wing from y = -2 to +2 (symmetry type 1). Its leading edge is
    # placed 0.25 c ahead of the CG (geometry axes: +x aft), so the moment reference is
    # the quarter chord, as wingdyn's default (the root pitch axis at 0.25 c).
    wing = ps.geometry.wing.Wing(
        wing_cross_sections=[root, tip],
        Ler_Gs_Cgs=(-0.25 * CHORD, -0.5 * SPAN, 0.0),
        num_chordwise_panels=NC,
        chordwise_spacing="uniform",
    )
    airplane = ps.geometry.airplane.Airplane(wings=[wing])

    operating_point = ps.operating_point.OperatingPoint(
        rho=RHO, vCg__E=SPEED, alpha=ALPHA_DEG, beta=0.0
    )
    return airplane, operating_point


def build_problem(num_steps):
    """Builds the unsteady problem: a static (motionless) wing, impulsively started."""
    airplane, operating_point = build_airplane()
    wing = airplane.wings[0]

    # All movement amplitudes are left at their zero defaults: fixed geometry. For
    # such a static Movement delta_time and num_steps can be given directly.
    wcs_movements = [
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(
            base_wing_cross_section=wcs
        )
        for wcs in wing.wing_cross_sections
    ]
    wing_movement = ps.movements.wing_movement.WingMovement(
        base_wing=wing, wing_cross_section_movements=wcs_movements
    )
    airplane_movement = ps.movements.airplane_movement.AirplaneMovement(
        base_airplane=airplane, wing_movements=[wing_movement]
    )
    movement = ps.movements.movement.Movement(
        airplane_movements=[airplane_movement],
        operating_point_movement=ps.movements.operating_point_movement.OperatingPointMovement(
            base_operating_point=operating_point
        ),
        delta_time=DT,
        num_steps=num_steps,
    )
    # Loads at every step (as wingdyn computes them), not only the final one.
    return ps.problems.UnsteadyProblem(movement=movement, only_final_results=False)


def solve(num_steps):
    """Runs the free-wake unsteady ring VLM; returns the solver and the run() times."""
    problem = build_problem(num_steps)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(
        unsteady_problem=problem
    )
    wall0, cpu0 = time.perf_counter(), time.process_time()
    solver.run(prescribed_wake=False, calculate_streamlines=False, show_progress=False)
    return solver, time.perf_counter() - wall0, time.process_time() - cpu0


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    num_steps = int(args[0]) if args else 160
    if "--warmup" in sys.argv:
        solve(2)

    solver, wall, cpu = solve(num_steps)
    problem = solver.unsteady_problem
    wing = problem.steady_problems[0].airplanes[0].wings[0]
    print(
        f"check: panels {wing.num_chordwise_panels} x {wing.num_spanwise_panels} = "
        f"{solver.num_panels}, span {wing.span:.3f} m, area "
        f"{problem.steady_problems[0].airplanes[0].s_ref:.3f} m^2, "
        f"dt {problem.delta_time:.4f} s, steps {problem.num_steps}"
    )

    # Final-step coefficients in wind axes (+x forward, +z down): CDi = -CFx, CL = -CFz;
    # Cm is the y moment coefficient (nose up positive) about the quarter chord.
    cf = problem.finalForceCoefficients_W[0]
    cm = problem.finalMomentCoefficients_W_CgP1[0]
    print(
        f"pterasoftware ar4: CL {-cf[2]:.5f} CDi {-cf[0]:.6f} Cm_c/4 {cm[1]:.5f} "
        f"steps {problem.num_steps} wall_s {wall:.3f} cpu_s {cpu:.3f}"
    )


if __name__ == "__main__":
    main()
