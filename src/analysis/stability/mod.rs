//! Aeroelastic stability about the steady reference: the structure's modes coupled
//! to the linearized UVLM, roots per speed, branches tracked across speeds by
//! eigenvector correlation, and the flutter and divergence speeds where a branch's
//! damping changes sign.
//!
//! - `config`: the `[stability]` table ([`StabilityConfig`]) and where a sweep flies
//!   ([`Place`]);
//! - `model`: [`AeroelasticModel`] (modes, damping, the linear UVLM on them);
//! - `roots`: the coupled discrete-time eigenproblem at one speed ([`Discrete`]).
mod config;
mod model;
mod roots;

pub use config::{parse_densities, parse_heights, Height, Place, SpeedList, StabilityConfig};
pub use model::{
    AeroelasticModel, ModelBuilder, DEFAULT_WAKE_CHORDS, MAX_PANELS, MAX_REFERENCE_ITERATIONS,
};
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
    /// No static aeroelastic reference at this speed.
    #[error("no static aeroelastic equilibrium at {speed} m/s: {reason}")]
    Reference {
        /// Speed, m/s.
        speed: f64,
        /// Why.
        reason: String,
    },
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
    /// Each branch's start in vacuo: its undamped natural frequency |lambda| / 2 pi,
    /// Hz (one branch per mode; two for an overdamped one, within the modes asked).
    pub structural_hz: Vec<f64>,
    /// The label of the mode each branch starts from.
    pub labels: Vec<&'static str>,
    /// Whether each speed has its own reference (a steady air load).
    pub per_speed_reference: bool,
}

/// The modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2).
pub fn mac(a: &[c64], b: &[c64]) -> f64 {
    let ab: c64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let na: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let nb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    ab.norm_sqr() / (na * nb).max(f64::MIN_POSITIVE)
}

/// Speeds from `--speed`: `FIRST:LAST:STEP` (LAST included when the steps reach it),
/// or a comma-separated list; checked by [`check_speeds`]. At most
/// [`MAX_SPEEDS`] speeds.
pub fn parse_speeds(spec: &str) -> Result<Vec<f64>, ModelError> {
    let bad = |why: &str| ModelError::invalid("--speed", spec, why);
    let number = |s: &str| -> Result<f64, ModelError> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad("FIRST:LAST:STEP or a comma-separated list of speeds in m/s"))
    };
    let speeds = if spec.contains(':') {
        let parts: Vec<f64> = spec.split(':').map(number).collect::<Result<_, _>>()?;
        let [first, last, step] = parts[..] else {
            return Err(bad("FIRST:LAST:STEP (three numbers)"));
        };
        if !(step > 0.0 && step.is_finite() && last >= first) {
            return Err(bad("a STEP > 0 and LAST >= FIRST"));
        }
        let count = ((last - first) / step * (1.0 + 1e-12)).floor() + 1.0;
        if count > MAX_SPEEDS as f64 {
            return Err(bad(&format!("at most {MAX_SPEEDS} speeds")));
        }
        (0..count as usize)
            .map(|k| first + k as f64 * step)
            .collect()
    } else {
        spec.split(',').map(number).collect::<Result<Vec<_>, _>>()?
    };
    if speeds.len() > MAX_SPEEDS {
        return Err(bad(&format!("at most {MAX_SPEEDS} speeds")));
    }
    check_speeds(&speeds)?;
    Ok(speeds)
}

/// The most speeds of one sweep.
pub const MAX_SPEEDS: usize = 10_000;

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

/// The models a sweep uses: one for every speed where the reference carries no air
/// load (the linear UVLM scales exactly with speed and density), else one per speed.
pub enum Models {
    /// One model for every speed.
    Shared(Box<AeroelasticModel>),
    /// A model per speed (built in parallel).
    PerSpeed(Vec<AeroelasticModel>),
}

impl Models {
    /// The models for `speeds` at `density`; `done` is called once per model built.
    pub fn build(
        builder: &ModelBuilder,
        speeds: &[f64],
        density: f64,
        done: &(dyn Fn() + Sync),
    ) -> Result<Self, StabilityError> {
        check_speeds(speeds)?;
        check_density(density)?;
        let first = builder.at(speeds[0], density)?;
        done();
        if !first.loaded {
            return Ok(Models::Shared(Box::new(first)));
        }
        use rayon::prelude::*;
        let rest: Vec<AeroelasticModel> = speeds[1..]
            .par_iter()
            .map(|&u| {
                let m = builder.at(u, density);
                done();
                m
            })
            .collect::<Result<_, _>>()?;
        Ok(Models::PerSpeed(
            std::iter::once(first).chain(rest).collect(),
        ))
    }

    /// The model of speed `k` of the sweep.
    pub fn get(&self, k: usize) -> &AeroelasticModel {
        match self {
            Models::Shared(m) => m,
            Models::PerSpeed(v) => &v[k.min(v.len() - 1)],
        }
    }
}

fn check_density(density: f64) -> Result<(), ModelError> {
    if !density.is_finite() || density <= 0.0 {
        return Err(ModelError::invalid(
            "--density",
            density,
            "a positive density (kg/m^3)",
        ));
    }
    Ok(())
}

/// Roots at every speed, each branch continued from its root at the previous speed
/// (the first from the structure in vacuo); a branch that lands on a root another
/// branch holds is restarted from its mode in vacuo; then the branches are matched to
/// the previous speed's by eigenvector correlation ([`mac`]). Returns the models with
/// the roots.
pub fn sweep(
    builder: &ModelBuilder,
    speeds: &[f64],
    density: f64,
    done: &(dyn Fn() + Sync),
) -> Result<(Sweep, Models), StabilityError> {
    let models = Models::build(builder, speeds, density, done)?;
    let mut points: Vec<SpeedRoots> = Vec::with_capacity(speeds.len());
    for (k, &speed) in speeds.iter().enumerate() {
        let model = models.get(k);
        let disc = Discrete::new(model, speed, density).map_err(StabilityError::Structure)?;
        let starts: Vec<c64> = match points.last() {
            Some(p) => p.roots.iter().map(|r| r.lambda).collect(),
            None => disc.in_vacuo.clone(),
        };
        let mut roots: Vec<Root> = starts.iter().map(|s| disc.root(model, *s)).collect();
        separate(&disc, model, &mut roots);
        if let Some(p) = points.last() {
            track(&p.roots, &mut roots);
        }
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
    let crossings = crossings(&models, &points, density);
    let first = models.get(0);
    let starts = Discrete::new(first, speeds[0], density)
        .map_err(StabilityError::Structure)?
        .in_vacuo;
    // Each branch's undamped frequency in vacuo, and the label of the mode nearest it.
    let structural_hz: Vec<f64> = starts
        .iter()
        .map(|l| l.norm() / (2.0 * std::f64::consts::PI))
        .collect();
    let labels = structural_hz
        .iter()
        .map(|f| {
            let k = (0..first.modes())
                .min_by(|&a, &b| {
                    (first.frequencies_hz[a] - f)
                        .abs()
                        .total_cmp(&(first.frequencies_hz[b] - f).abs())
                })
                .unwrap_or(0);
            first.labels.get(k).copied().unwrap_or("")
        })
        .collect();
    let sweep = Sweep {
        density,
        points,
        crossings,
        structural_hz,
        labels,
        per_speed_reference: matches!(models, Models::PerSpeed(_)),
    };
    Ok((sweep, models))
}

/// Match the roots to the previous speed's branches by eigenvector correlation: the
/// greedy assignment of the largest MACs, taken where it correlates better in total
/// than continuation's own order (by more than 0.1, so near-ties keep the order).
fn track(prev: &[Root], roots: &mut [Root]) {
    let n = prev.len().min(roots.len());
    let m: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| mac(&prev[i].vector, &roots[j].vector))
                .collect()
        })
        .collect();
    let mut pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).collect();
    pairs.sort_by(|a, b| m[b.0][b.1].total_cmp(&m[a.0][a.1]));
    let (mut of_branch, mut taken) = (vec![usize::MAX; n], vec![false; n]);
    for (i, j) in pairs {
        if of_branch[i] == usize::MAX && !taken[j] {
            of_branch[i] = j;
            taken[j] = true;
        }
    }
    let greedy: f64 = (0..n).map(|i| m[i][of_branch[i]]).sum();
    let kept: f64 = (0..n).map(|i| m[i][i]).sum();
    if greedy > kept + 0.1 {
        let old = roots.to_vec();
        for i in 0..n {
            roots[i] = old[of_branch[i]].clone();
        }
    }
}

/// Two branches on one root: the later one restarts from its own start in vacuo,
/// then from every other start, until it lands on a root of its own.
fn separate(disc: &Discrete, model: &AeroelasticModel, roots: &mut [Root]) {
    let clash = |roots: &[Root], k: usize| {
        (0..k).any(|j| (roots[j].lambda - roots[k].lambda).norm() < 1e-7 * roots[k].lambda.norm())
    };
    for k in 1..roots.len() {
        if !clash(roots, k) {
            continue;
        }
        let order = std::iter::once(k).chain((0..disc.in_vacuo.len()).filter(|&j| j != k));
        for j in order {
            roots[k] = disc.root(model, disc.in_vacuo[j]);
            if !clash(roots, k) {
                break;
            }
        }
    }
}

/// Sign changes of Re(lambda) between neighbouring speeds on each branch, refined by
/// the secant method on the speed.
fn crossings(models: &Models, points: &[SpeedRoots], density: f64) -> Vec<Crossing> {
    let mut out = Vec::new();
    for (k, w) in points.windows(2).enumerate() {
        // Between two speeds of per-speed references the lower one's model serves
        // (the refined speed is then that of its linearization).
        let model = models.get(k);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn root(lambda: c64, vector: Vec<c64>) -> Root {
        Root {
            z: lambda.exp(),
            lambda,
            vector,
            converged: true,
            iterations: 1,
        }
    }

    fn c(re: f64) -> c64 {
        c64::new(re, 0.0)
    }

    /// Two branches whose continuation swapped them (each landed on the other's root)
    /// are put back by their eigenvectors; a near-tie keeps continuation's order.
    #[test]
    fn branches_follow_their_eigenvectors() {
        let prev = vec![
            root(c64::new(-1.0, 10.0), vec![c(1.0), c(0.1)]),
            root(c64::new(-2.0, 11.0), vec![c(0.1), c(1.0)]),
        ];
        let mut swapped = vec![
            root(c64::new(-2.1, 11.2), vec![c(0.12), c(1.0)]),
            root(c64::new(-0.9, 10.1), vec![c(1.0), c(0.08)]),
        ];
        track(&prev, &mut swapped);
        assert!((swapped[0].lambda.im - 10.1).abs() < 1e-12);
        assert!((swapped[1].lambda.im - 11.2).abs() < 1e-12);
        let mut tie = vec![
            root(c64::new(-1.0, 10.0), vec![c(1.0), c(1.0)]),
            root(c64::new(-2.0, 11.0), vec![c(1.0), c(0.97)]),
        ];
        track(&prev, &mut tie);
        assert!((tie[0].lambda.im - 10.0).abs() < 1e-12);
    }

    #[test]
    fn mac_is_one_for_parallel_and_zero_for_orthogonal_vectors() {
        let a = [c64::new(1.0, 2.0), c64::new(0.5, -1.0)];
        let b: Vec<c64> = a.iter().map(|x| x * c64::new(0.3, -4.0)).collect();
        assert!((mac(&a, &b) - 1.0).abs() < 1e-12);
        let e1 = [c(1.0), c(0.0)];
        let e2 = [c(0.0), c(1.0)];
        assert!(mac(&e1, &e2).abs() < 1e-15);
    }
}
