//! Aeroelastic stability about the steady reference: the structure's modes coupled
//! to the linearized UVLM, roots per speed, branches tracked across speeds by
//! eigenvector correlation, and the flutter and divergence speeds where a branch's
//! damping changes sign.
//!
//! - `model`: [`AeroelasticModel`] (modes, damping, the linear UVLM on them);
//! - `roots`: the coupled discrete-time eigenproblem at one speed ([`Discrete`]).
mod model;
mod roots;

pub use model::{AeroelasticModel, DEFAULT_WAKE_CHORDS, MAX_PANELS};
pub use roots::{Discrete, Root};

use faer::c64;
use wingdyn_aero::AeroError;

use crate::model::ModelError;

/// Why a stability analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    /// An input outside its range.
    #[error(transparent)]
    Invalid(#[from] ModelError),
    /// The linear UVLM could not be built.
    #[error("the linearized UVLM: {0}")]
    Aero(#[from] AeroError),
    /// The structure cannot be analysed.
    #[error("{0}")]
    Structure(String),
}

/// The roots of every branch at one speed.
#[derive(Debug, Clone)]
pub struct SpeedRoots {
    /// Speed, m/s.
    pub speed: f64,
    /// Aero step, s.
    pub dt: f64,
    /// One root per branch (branch k starts from mode k in vacuo).
    pub roots: Vec<Root>,
    /// Correlation (MAC) of each branch's eigenvector with its value at the previous
    /// speed (1 at the first speed).
    pub correlation: Vec<f64>,
}

/// Where a branch's damping changes sign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Branch (0-based; the mode it starts from).
    pub branch: usize,
    /// Flutter (an oscillating root) or divergence (a real one).
    pub kind: CrossingKind,
    /// Speed of the crossing, m/s (refined on the linear model to 1e-6).
    pub speed: f64,
    /// Frequency there, Hz (0 for divergence).
    pub frequency_hz: f64,
    /// True where damping goes from negative growth to growth with speed.
    pub onset: bool,
}

/// The kind of a [`Crossing`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrossingKind {
    /// An oscillating root crosses into growth.
    Flutter,
    /// A real root crosses z = 1.
    Divergence,
}

impl CrossingKind {
    /// "flutter" or "divergence".
    pub fn name(self) -> &'static str {
        match self {
            CrossingKind::Flutter => "flutter",
            CrossingKind::Divergence => "divergence",
        }
    }
}

/// A speed sweep at one density.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Density, kg/m^3.
    pub density: f64,
    /// Roots per speed, speeds increasing.
    pub points: Vec<SpeedRoots>,
    /// Damping sign changes, by speed.
    pub crossings: Vec<Crossing>,
}

/// The modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2).
pub fn mac(a: &[c64], b: &[c64]) -> f64 {
    let ab: c64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let na: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let nb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    ab.norm_sqr() / (na * nb).max(f64::MIN_POSITIVE)
}

/// Check a speed list: non-empty, positive, finite, increasing.
pub fn check_speeds(speeds: &[f64]) -> Result<(), ModelError> {
    if speeds.is_empty() {
        return Err(ModelError::invalid(
            "--speed",
            "an empty list",
            "one speed or more (m/s)",
        ));
    }
    if let Some(v) = speeds.iter().find(|v| !v.is_finite() || **v <= 0.0) {
        return Err(ModelError::invalid(
            "--speed",
            v,
            "positive finite speeds (m/s)",
        ));
    }
    if speeds.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ModelError::invalid(
            "--speed",
            format!("{speeds:?}"),
            "increasing speeds",
        ));
    }
    Ok(())
}

/// Roots at every speed, each branch continued from its root at the previous speed
/// (the first from the structure in vacuo), then checked by eigenvector correlation:
/// a branch that lands on a root another branch holds better is restarted from its
/// mode in vacuo.
pub fn sweep(
    model: &AeroelasticModel,
    speeds: &[f64],
    density: f64,
) -> Result<Sweep, StabilityError> {
    check_speeds(speeds)?;
    if !density.is_finite() || density <= 0.0 {
        return Err(
            ModelError::invalid("--density", density, "a positive density (kg/m^3)").into(),
        );
    }
    let mut points: Vec<SpeedRoots> = Vec::with_capacity(speeds.len());
    for &speed in speeds {
        let disc = Discrete::new(model, speed, density).map_err(StabilityError::Structure)?;
        let starts: Vec<c64> = match points.last() {
            Some(p) => p.roots.iter().map(|r| r.lambda).collect(),
            None => disc.in_vacuo.clone(),
        };
        let mut roots: Vec<Root> = starts.iter().map(|s| disc.root(model, *s)).collect();
        separate(&disc, model, &mut roots);
        let correlation = match points.last() {
            Some(p) => p
                .roots
                .iter()
                .zip(&roots)
                .map(|(a, b)| mac(&a.vector, &b.vector))
                .collect(),
            None => vec![1.0; roots.len()],
        };
        points.push(SpeedRoots {
            speed,
            dt: disc.dt,
            roots,
            correlation,
        });
    }
    let crossings = crossings(model, &points, density);
    Ok(Sweep {
        density,
        points,
        crossings,
    })
}

/// Two branches on one root: the later one restarts from its mode in vacuo.
fn separate(disc: &Discrete, model: &AeroelasticModel, roots: &mut [Root]) {
    for k in 1..roots.len() {
        let clash = (0..k).any(|j| (roots[j].z - roots[k].z).norm() < 1e-8);
        if clash {
            if let Some(start) = disc.in_vacuo.get(k) {
                roots[k] = disc.root(model, *start);
            }
        }
    }
}

/// Sign changes of Re(lambda) between neighbouring speeds on each branch, refined by
/// the secant method on the speed.
fn crossings(model: &AeroelasticModel, points: &[SpeedRoots], density: f64) -> Vec<Crossing> {
    let mut out = Vec::new();
    for w in points.windows(2) {
        for b in 0..w[0].roots.len() {
            let (r0, r1) = (&w[0].roots[b], &w[1].roots[b]);
            if !(r0.converged && r1.converged) || (r0.lambda.re < 0.0) == (r1.lambda.re < 0.0) {
                continue;
            }
            let (speed, root) = refine(model, density, (w[0].speed, r0), (w[1].speed, r1));
            let real = root.lambda.im.abs() < 1e-6 * root.lambda.norm().max(1e-12);
            out.push(Crossing {
                branch: b,
                kind: if real {
                    CrossingKind::Divergence
                } else {
                    CrossingKind::Flutter
                },
                speed,
                frequency_hz: if real { 0.0 } else { root.frequency_hz() },
                onset: r1.lambda.re > 0.0,
            });
        }
    }
    out.sort_by(|a, b| a.speed.total_cmp(&b.speed));
    out
}

/// The speed between two bracketing roots where Re(lambda) = 0 (regula falsi on the
/// speed, each root continued from the nearer bracket), to 1e-6 relative.
fn refine(
    model: &AeroelasticModel,
    density: f64,
    (mut ua, ra): (f64, &Root),
    (mut ub, rb): (f64, &Root),
) -> (f64, Root) {
    let (mut ga, mut gb) = (ra.lambda.re, rb.lambda.re);
    let mut best = ra.clone();
    let mut start = ra.lambda;
    let mut u = ua;
    for _ in 0..40 {
        u = ua - ga * (ub - ua) / (gb - ga);
        let Ok(disc) = Discrete::new(model, u, density) else {
            break;
        };
        let r = disc.root(model, start);
        if !r.converged {
            break;
        }
        let g = r.lambda.re;
        start = r.lambda;
        best = r;
        if (ub - ua).abs() <= 1e-6 * u || g == 0.0 {
            break;
        }
        if (g < 0.0) == (ga < 0.0) {
            (ua, ga) = (u, g);
        } else {
            (ub, gb) = (u, g);
        }
        if (g.abs()) < 1e-10 * best.lambda.norm() {
            break;
        }
    }
    (u, best)
}
