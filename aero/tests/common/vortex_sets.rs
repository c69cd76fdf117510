//! Vortex segment sets and target points for checking fast summation against the
//! direct sum: a random cloud and the free wakes the solver itself rolls up (shared by
//! the tests, the treecode example and the benchmarks, each using a part).
#![allow(dead_code)]

use wingdyn_aero::kernels::{Core, Points, Segments};
use wingdyn_aero::lattice::{grid_segments, Mirrors};
use wingdyn_aero::{build_mesh, AeroConfig, GroundConfig, SummationConfig, UvlmSolver};

#[derive(Clone)]
/// A set: its segments, target points, name and the vortex core the solver uses on it.
pub struct VortexSet {
    pub name: String,
    /// Mirror copies in `pts` (2 with a ground plane: the points, then their images).
    pub copies: usize,
    pub segs: Segments,
    pub pts: Points,
    pub core: Core,
}

/// Deterministic uniform numbers in [0, 1) (a 64-bit LCG, Knuth's MMIX constants).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` segments of length up to 0.2 with circulations in [-1, 1] and `m` target points,
/// uniform in the box [0, 4] x [-2, 2] x [-0.5, 0.5].
pub fn random_cloud(n: usize, m: usize, seed: u64) -> VortexSet {
    let mut r = Lcg(seed);
    let p = |r: &mut Lcg| [4.0 * r.next(), 4.0 * r.next() - 2.0, r.next() - 0.5];
    let mut segs = Segments::default();
    for _ in 0..n {
        let a = p(&mut r);
        let d = [
            0.2 * r.next() - 0.1,
            0.2 * r.next() - 0.1,
            0.2 * r.next() - 0.1,
        ];
        segs.push(
            a,
            [a[0] + d[0], a[1] + d[1], a[2] + d[2]],
            2.0 * r.next() - 1.0,
        );
    }
    let mut pts = Points::default();
    for _ in 0..m {
        pts.push(p(&mut r));
    }
    VortexSet {
        name: format!("random {n}"),
        copies: 1,
        segs,
        pts,
        core: Core::Vatistas {
            rc4: 0.01f64.powi(4),
        },
    }
}

/// The AR 4 reference wing (4 x `ns` panels, alpha 5 deg, U = 10 m/s, dt = c / (4 U))
/// after `steps` free-wake steps (direct sum), at height `ground` if given.
pub fn ar4_config(ns: usize, steps: usize, ground: Option<f64>) -> AeroConfig {
    let mut cfg = AeroConfig::default();
    cfg.surface.span = 4.0;
    cfg.surface.nc = 4;
    cfg.surface.ns = ns;
    cfg.surface.incidence_deg = 5.0;
    cfg.flow.speed = 10.0;
    cfg.time.dt = Some(1.0 / 40.0);
    cfg.time.steps = Some(steps);
    cfg.ground = ground.map(|height| GroundConfig { height });
    cfg.summation = SummationConfig::Direct {};
    cfg.output.wake_every = 0;
    cfg
}

/// The free wake of [`ar4_config`] as segments, its nodes as targets (with their
/// mirror images where there is a ground plane, as the solver evaluates them).
pub fn ar4_wake(ns: usize, steps: usize, ground: Option<f64>) -> VortexSet {
    let cfg = ar4_config(ns, steps, ground);
    let mesh = build_mesh(&cfg).unwrap();
    let mut solver = UvlmSolver::from_config(&cfg).unwrap();
    let vel = vec![[0.0; 3]; mesh.nodes.len()];
    for n in 0..steps {
        solver
            .step(n as f64 * solver.dt(), &mesh.nodes, &vel)
            .unwrap();
    }
    let snap = solver.wake_snapshot(0).unwrap();
    let mut segs = Segments::default();
    grid_segments(&snap.nodes, snap.rows, snap.ns, |a, b, inc| {
        let g: f64 = inc.iter().map(|c| c.sign * snap.gamma[c.ring]).sum();
        segs.push(a, b, g);
    });
    let pts = Mirrors::new(ground.is_some(), false).extend_points(&Points::from_slice(&snap.nodes));
    let place = ground.map_or("free air".to_string(), |h| format!("h = {h} c"));
    let rc = cfg.core.radius_for(mesh.smallest_edge());
    VortexSet {
        name: format!("AR4 4x{ns} free wake, {steps} steps, {place}"),
        copies: if ground.is_some() { 2 } else { 1 },
        segs,
        pts,
        core: Core::Vatistas { rc4: rc.powi(4) },
    }
}
