//! Damping and frequency of the modes in sampled time histories, by the matrix-pencil
//! method (Hua & Sarkar, IEEE Trans. ASSP 38, 1990), with several channels sharing
//! their poles: `wingdyn identify`.
//!
//! Each channel y_c(k dt) = sum_i R_ci z_i^k, z_i = exp(s_i dt). The Hankel matrices
//! of the channels (rows of L + 1 consecutive samples, pencil parameter L = N / 2)
//! are stacked; the right singular vectors V of the M largest singular values span
//! the signal space, and the poles are the eigenvalues of V2^T pinv(V1^T), V1 and V2
//! being V without its last and its first row. The model order M is the number of
//! singular values above `rel_threshold` times the largest (or given). Residues by
//! least squares; real signals give complex-conjugate pairs, reported once.
//!
//! The uncertainty of each estimate is the largest deviation from it of the same
//! fit on the first and on the last two thirds of the window: it is small for a
//! stationary linear response and grows where the response is not a sum of damped
//! exponentials over the window (nonlinearity, a transient not yet died out, noise).
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// A mode found in the histories.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct IdentifiedMode {
    /// Frequency (Hz): the damped frequency |Im s| / 2 pi.
    pub frequency_hz: f64,
    /// Damping ratio zeta = -Re s / |s| (negative: the mode grows).
    pub damping_ratio: f64,
    /// Growth rate Re s (1/s; positive: the mode grows).
    pub growth_rate: f64,
    /// Amplitude per channel at the window's start (peak of the mode's oscillation).
    pub amplitudes: Vec<f64>,
    /// Uncertainty of the frequency (Hz), from the sub-window fits.
    pub frequency_uncertainty_hz: f64,
    /// Uncertainty of the damping ratio, from the sub-window fits.
    pub damping_uncertainty: f64,
}

/// What the fit found, the modes by decreasing amplitude.
#[derive(Debug, Clone, Serialize)]
pub struct Identified {
    /// Oscillating modes (pole pairs), largest first.
    pub modes: Vec<IdentifiedMode>,
    /// Model order used (poles, a pair counting two).
    pub order: usize,
    /// Relative RMS of the reconstruction error over the window.
    pub residual: f64,
    /// Samples per channel used.
    pub samples: usize,
}

/// Fit options.
#[derive(Debug, Clone, Copy)]
pub struct IdentifyOptions {
    /// Model order (poles); `None`: from the singular values.
    pub order: Option<usize>,
    /// Singular values kept above this fraction of the largest.
    pub rel_threshold: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            order: None,
            rel_threshold: 1e-6,
        }
    }
}

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum IdentifyError {
    /// Not enough samples.
    #[error("{samples} samples per channel: the matrix pencil needs at least 8")]
    TooShort {
        /// Samples given.
        samples: usize,
    },
    /// Channels of different lengths, or none.
    #[error("channels of {0}: all the same length, at least one")]
    Channels(String),
    /// A sample that is not finite.
    #[error("channel {channel}, sample {sample}: {value} is not finite")]
    NonFinite {
        /// Channel index.
        channel: usize,
        /// Sample index.
        sample: usize,
        /// Value.
        value: f64,
    },
    /// The order asked does not fit the window.
    #[error("order {order}: allowed 1 ..= {max} for {samples} samples")]
    Order {
        /// Order asked.
        order: usize,
        /// Largest order for the window.
        max: usize,
        /// Samples per channel.
        samples: usize,
    },
    /// Every channel is zero (nothing to fit).
    #[error("every channel is zero over the window")]
    Zero,
}

/// Poles s_i (1/s) and the reconstruction of one window.
struct Fit {
    poles: Vec<Complex<f64>>,
    residues: DMatrix<Complex<f64>>,
    residual: f64,
}

/// Identify the modes in `channels`, sampled every `dt` seconds.
pub fn identify(
    channels: &[Vec<f64>],
    dt: f64,
    opts: &IdentifyOptions,
) -> Result<Identified, IdentifyError> {
    let n = check(channels)?;
    let full = fit(channels, dt, opts)?;
    let order = full.poles.len();
    let sub = |range: std::ops::Range<usize>| -> Option<Fit> {
        let part: Vec<Vec<f64>> = channels.iter().map(|c| c[range.clone()].to_vec()).collect();
        let o = IdentifyOptions {
            order: Some(order),
            ..*opts
        };
        fit(&part, dt, &o).ok()
    };
    let third = n / 3;
    let subs: Vec<Fit> = [sub(0..n - third), sub(third..n)]
        .into_iter()
        .flatten()
        .collect();
    let mut modes: Vec<IdentifiedMode> = Vec::new();
    for (i, s) in full.poles.iter().enumerate() {
        if s.im <= 0.0 {
            continue;
        }
        let (f, z) = freq_damp(*s);
        let (mut df, mut dz) = (0.0_f64, 0.0_f64);
        for sf in &subs {
            if let Some(near) = sf
                .poles
                .iter()
                .filter(|p| p.im > 0.0)
                .min_by(|a, b| (*a - s).norm().total_cmp(&(*b - s).norm()))
            {
                let (f2, z2) = freq_damp(*near);
                df = df.max((f2 - f).abs());
                dz = dz.max((z2 - z).abs());
            }
        }
        modes.push(IdentifiedMode {
            frequency_hz: f,
            damping_ratio: z,
            growth_rate: s.re,
            amplitudes: (0..channels.len())
                .map(|c| 2.0 * full.residues[(c, i)].norm())
                .collect(),
            frequency_uncertainty_hz: df,
            damping_uncertainty: dz,
        });
    }
    let size = |m: &IdentifiedMode| m.amplitudes.iter().fold(0.0_f64, |a, b| a.max(*b));
    modes.sort_by(|a, b| size(b).total_cmp(&size(a)));
    Ok(Identified {
        modes,
        order,
        residual: full.residual,
        samples: n,
    })
}

fn freq_damp(s: Complex<f64>) -> (f64, f64) {
    (s.im.abs() / (2.0 * std::f64::consts::PI), -s.re / s.norm())
}

/// Samples per channel, once the channels are checked.
fn check(channels: &[Vec<f64>]) -> Result<usize, IdentifyError> {
    let lens: Vec<usize> = channels.iter().map(Vec::len).collect();
    let n = match lens.first() {
        Some(&n) if lens.iter().all(|&l| l == n) => n,
        _ => return Err(IdentifyError::Channels(format!("lengths {lens:?}"))),
    };
    if n < 8 {
        return Err(IdentifyError::TooShort { samples: n });
    }
    for (c, ch) in channels.iter().enumerate() {
        if let Some(k) = ch.iter().position(|v| !v.is_finite()) {
            return Err(IdentifyError::NonFinite {
                channel: c,
                sample: k,
                value: ch[k],
            });
        }
    }
    if channels.iter().flatten().all(|v| *v == 0.0) {
        return Err(IdentifyError::Zero);
    }
    Ok(n)
}

/// The matrix-pencil fit of one window.
fn fit(channels: &[Vec<f64>], dt: f64, opts: &IdentifyOptions) -> Result<Fit, IdentifyError> {
    let n = check(channels)?;
    let l = n / 2;
    let rows = n - l;
    let nc = channels.len();
    let hankel = DMatrix::from_fn(nc * rows, l + 1, |r, j| channels[r / rows][r % rows + j]);
    let svd = hankel.svd(false, true);
    let sv = &svd.singular_values;
    let max_order = l.min(nc * rows);
    let order = match opts.order {
        Some(o) if o == 0 || o > max_order => {
            return Err(IdentifyError::Order {
                order: o,
                max: max_order,
                samples: n,
            })
        }
        Some(o) => o,
        None => sv
            .iter()
            .filter(|s| **s > opts.rel_threshold * sv[0])
            .count()
            .clamp(1, max_order),
    };
    // Right singular vectors as columns: V = v_t^T, (l + 1) x order.
    let v_t = svd.v_t.as_ref().map(|v| v.rows(0, order).into_owned());
    let Some(v_t) = v_t else {
        return Err(IdentifyError::Zero);
    };
    let v = v_t.transpose();
    let v1 = v.rows(0, l).into_owned();
    let v2 = v.rows(1, l).into_owned();
    let pinv = v1
        .transpose()
        .pseudo_inverse(1e-14)
        .map_err(|_| IdentifyError::Zero)?;
    let a = v2.transpose() * pinv;
    let z = a.complex_eigenvalues();
    let poles: Vec<Complex<f64>> = z.iter().map(|z| z.ln() / dt).collect();
    // Residues: y_c(k) = sum_i R_ci z_i^k, least squares over every sample.
    let basis = DMatrix::from_fn(n, order, |k, i| z[i].powf(k as f64));
    let bsvd = basis.clone().svd(true, true);
    let mut residues = DMatrix::zeros(nc, order);
    let (mut err2, mut sig2) = (0.0, 0.0);
    for (c, ch) in channels.iter().enumerate() {
        let y = DVector::from_iterator(n, ch.iter().map(|v| Complex::new(*v, 0.0)));
        let r = bsvd.solve(&y, 1e-14).map_err(|_| IdentifyError::Zero)?;
        let back = &basis * &r;
        err2 += (back - &y).norm_squared();
        sig2 += y.norm_squared();
        residues.row_mut(c).copy_from(&r.transpose());
    }
    Ok(Fit {
        poles,
        residues,
        residual: (err2 / sig2).sqrt(),
    })
}
