//! Vertical gust fields convecting with the free stream.

use crate::config::GustConfig;

/// Gust velocity w (m/s, +z up) at position x and time t.
///
/// s = x0 + U t - x is the distance penetrated behind the gust front (which starts at
/// x0 and convects with the free stream U along +x); w = 0 for s < 0.
/// One-minus-cosine per CS-25.341(a): U_ds = U_ref F_g (H / 107 m)^(1/6),
/// w = (U_ds / 2)(1 - cos(pi s / H)) for 0 <= s <= 2H.
pub fn gust_velocity(gust: &GustConfig, speed: f64, x: f64, t: f64) -> f64 {
    match *gust {
        GustConfig::None => 0.0,
        GustConfig::SharpEdged { amplitude, x0 } => {
            let s = x0 + speed * t - x;
            if s >= 0.0 {
                amplitude
            } else {
                0.0
            }
        }
        GustConfig::OneMinusCosine {
            gradient,
            u_ref,
            alleviation,
            x0,
            ..
        } => {
            let s = x0 + speed * t - x;
            if (0.0..=2.0 * gradient).contains(&s) {
                let uds = design_gust_velocity(gradient, u_ref, alleviation);
                0.5 * uds * (1.0 - (std::f64::consts::PI * s / gradient).cos())
            } else {
                0.0
            }
        }
        GustConfig::Sinusoidal {
            amplitude,
            wavelength,
            x0,
        } => {
            let s = x0 + speed * t - x;
            if s >= 0.0 {
                amplitude * (2.0 * std::f64::consts::PI * s / wavelength).sin()
            } else {
                0.0
            }
        }
    }
}

/// Design gust velocity U_ds = U_ref F_g (H / 107 m)^(1/6) (CS-25.341(a)(1)), m/s.
pub fn design_gust_velocity(gradient: f64, u_ref: f64, alleviation: f64) -> f64 {
    u_ref * alleviation * (gradient / 107.0).powf(1.0 / 6.0)
}
