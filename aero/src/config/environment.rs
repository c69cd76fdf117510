//! The air around the surface: the ground plane and the gust field.

use serde::{Deserialize, Serialize};

/// Ground plane at z = 0 (image method).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundConfig {
    /// Height of the surface above the ground: added to every z of the mesh, m (> 0).
    /// With the default origin this is the height of the root pitch-axis point.
    pub height: f64,
}

/// Vertical gust field w(s), s = x0 + U t - x the distance penetrated behind the gust
/// front, which starts at x = x0 and convects with the free stream. w > 0 is upward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GustConfig {
    /// No gust.
    #[default]
    None,
    /// w = amplitude for s >= 0.
    SharpEdged {
        /// Gust velocity, m/s (finite, |w| < speed).
        amplitude: f64,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
    },
    /// CS-25.341(a): w = (U_ds/2)(1 - cos(pi s / H)) for 0 <= s <= 2H,
    /// U_ds = U_ref F_g (H / 107 m)^(1/6).
    OneMinusCosine {
        /// Gust gradient H, m, in [9, 107] unless `allow_any_gradient`.
        gradient: f64,
        /// Reference gust velocity U_ref (EAS), m/s (> 0). Default: CS-25.341(a)(5)(i)
        /// at `altitude` ([`crate::gust::reference_gust_velocity`]), 17.07 at sea level.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        u_ref: Option<f64>,
        /// Flight-profile alleviation factor F_g, in (0, 1]. Default: from `profile`
        /// when given, else 1.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        alleviation: Option<f64>,
        /// Altitude, m, in [0, 18288] (60000 ft): where U_ref and F_g are taken.
        /// Default 0.
        #[serde(default)]
        altitude: f64,
        /// The aircraft's flight profile, from which F_g follows (CS-25.341(a)(6)).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        profile: Option<FlightProfile>,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
        /// Accept any gradient > 0 (for tests and scaled models). Default false.
        #[serde(default)]
        allow_any_gradient: bool,
    },
    /// w = amplitude sin(2 pi s / wavelength) for s >= 0.
    Sinusoidal {
        /// Amplitude, m/s.
        amplitude: f64,
        /// Wavelength, m (> 0).
        wavelength: f64,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
    },
}

/// The masses and ceiling CS-25.341(a)(6) derives the flight-profile alleviation
/// factor from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightProfile {
    /// Maximum operating altitude Z_mo, m (> 0).
    pub zmo: f64,
    /// Maximum take-off weight (mass), kg (> 0).
    pub mtow: f64,
    /// Maximum landing weight, kg, in (0, mtow].
    pub mlw: f64,
    /// Maximum zero-fuel weight, kg, in (0, mtow].
    pub mzfw: f64,
}
