//! Vertical gust fields convecting with the free stream.

use crate::config::{FlightProfile, GustConfig};

/// Gust velocity w (m/s, +z up) at position x and time t.
///
/// s = x0 + U t - x is the distance penetrated behind the gust front (which starts at
/// x0 and convects with the free stream U along +x); w = 0 for s < 0.
/// One-minus-cosine per CS-25.341(a): U_ds = U_ref F_g (H / 107 m)^(1/6),
/// w = (U_ds / 2)(1 - cos(pi s / H)) for 0 <= s <= 2H, U_ds an equivalent airspeed,
/// so the true gust velocity at air density rho is U_ds sqrt(rho_0 / rho) (rho_0 =
/// 1.225 kg/m^3, sea level ISA). `flow` is (free-stream speed, density).
pub fn gust_velocity(gust: &GustConfig, flow: (f64, f64), x: f64, t: f64) -> f64 {
    let (speed, density) = flow;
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
        GustConfig::OneMinusCosine { gradient, x0, .. } => {
            let s = x0 + speed * t - x;
            if (0.0..=2.0 * gradient).contains(&s) {
                let uds =
                    gust.design_velocity().unwrap_or(0.0) * (SEA_LEVEL_DENSITY / density).sqrt();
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

/// ISA sea-level density, kg/m^3: equivalent airspeeds are true airspeeds there.
pub const SEA_LEVEL_DENSITY: f64 = 1.225;

/// 15000 ft and 60000 ft in m: the corners of CS-25.341(a)(5)(i)'s U_ref.
const FT_15000: f64 = 4572.0;
/// The top of the reference gust velocity's range.
pub const FT_60000: f64 = 18288.0;

/// Reference gust velocity U_ref (EAS, m/s) at `altitude` (m), CS-25.341(a)(5)(i):
/// 17.07 m/s at sea level, linearly down to 13.41 m/s at 15000 ft, then linearly to
/// 6.36 m/s at 60000 ft.
pub fn reference_gust_velocity(altitude: f64) -> f64 {
    let lerp = |a: f64, b: f64, f: f64| a + (b - a) * f.clamp(0.0, 1.0);
    if altitude <= FT_15000 {
        lerp(17.07, 13.41, altitude / FT_15000)
    } else {
        lerp(13.41, 6.36, (altitude - FT_15000) / (FT_60000 - FT_15000))
    }
}

/// Flight-profile alleviation factor F_g at `altitude` (m), CS-25.341(a)(6): at sea
/// level F_g = (F_gz + F_gm) / 2 with F_gz = 1 - Z_mo / 76200 m and F_gm = sqrt(R2
/// tan(pi R1 / 4)), R1 = MLW / MTOW, R2 = MZFW / MTOW; it rises linearly to 1 at Z_mo.
pub fn flight_profile_alleviation(p: &FlightProfile, altitude: f64) -> f64 {
    let (r1, r2) = (p.mlw / p.mtow, p.mzfw / p.mtow);
    let fgz = 1.0 - p.zmo / 76200.0;
    let fgm = (r2 * (std::f64::consts::PI * r1 / 4.0).tan()).sqrt();
    let sea_level = 0.5 * (fgz + fgm);
    sea_level + (1.0 - sea_level) * (altitude / p.zmo).clamp(0.0, 1.0)
}

impl GustConfig {
    /// The design gust velocity of a one-minus-cosine gust, m/s (EAS): U_ref (given,
    /// or at the altitude) times F_g (given, or from the flight profile, or 1) times
    /// (H / 107 m)^(1/6).
    pub fn design_velocity(&self) -> Option<f64> {
        match self {
            GustConfig::OneMinusCosine {
                gradient,
                u_ref,
                alleviation,
                altitude,
                profile,
                ..
            } => {
                let u_ref = u_ref.unwrap_or_else(|| reference_gust_velocity(*altitude));
                let fg = match (alleviation, profile) {
                    (Some(f), _) => *f,
                    (None, Some(p)) => flight_profile_alleviation(p, *altitude),
                    (None, None) => 1.0,
                };
                Some(design_gust_velocity(*gradient, u_ref, fg))
            }
            _ => None,
        }
    }
}
