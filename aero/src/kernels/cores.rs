//! Vortex core models: the configured [`Core`] with its precomputed parameters, and the
//! core factor K(|c|^2, |r0|^2) of each model used inside the loops.

use crate::config::CoreConfig;

/// Guards 0/0 at segment end points and on zero-length segments (gives v = 0 there).
pub(super) const TINY: f64 = 1e-30;

/// Core model with precomputed parameters (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Core {
    /// Vatistas n = 2 with r_c^4.
    Vatistas {
        /// r_c^4, m^4.
        rc4: f64,
    },
    /// Lamb-Oseen with 1.25643 / r_c^2.
    LambOseen {
        /// 1.25643 / r_c^2, 1/m^2.
        a: f64,
    },
    /// Cut-off with r_c^2.
    CutOff {
        /// r_c^2, m^2.
        rc2: f64,
    },
}

impl Core {
    /// The model of `c` with core radius `radius` (m).
    pub fn new(c: CoreConfig, radius: f64) -> Self {
        match c {
            CoreConfig::Vatistas { .. } => Core::Vatistas {
                rc4: radius.powi(4),
            },
            CoreConfig::LambOseen { .. } => Core::LambOseen {
                a: 1.25643 / (radius * radius),
            },
            CoreConfig::CutOff { .. } => Core::CutOff {
                rc2: radius * radius,
            },
        }
    }
}

pub(super) trait CoreFactor: Copy + Send + Sync {
    /// Core factor K = mult / den as the pair (mult, den), from |c|^2, |r0|^2, 1/|r0|^2.
    fn k(self, c2: f64, l2: f64, inv_l2: f64) -> (f64, f64);
}

#[derive(Clone, Copy)]
pub(super) struct Vat(pub(super) f64);
impl CoreFactor for Vat {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64, _inv_l2: f64) -> (f64, f64) {
        (1.0, (c2 * c2 + self.0 * l2 * l2 + TINY).sqrt())
    }
}
#[derive(Clone, Copy)]
pub(super) struct Lamb(pub(super) f64);
impl CoreFactor for Lamb {
    #[inline(always)]
    fn k(self, c2: f64, _l2: f64, inv_l2: f64) -> (f64, f64) {
        (1.0 - (-self.0 * c2 * inv_l2).exp(), c2 + TINY)
    }
}
#[derive(Clone, Copy)]
pub(super) struct Cut(pub(super) f64);
impl CoreFactor for Cut {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64, _inv_l2: f64) -> (f64, f64) {
        let keep = if c2 > self.0 * l2 { 1.0 } else { 0.0 };
        (keep, c2 + TINY)
    }
}
