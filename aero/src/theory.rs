//! Closed-form references of thin-airfoil unsteady aerodynamics (for validation):
//! Wagner, Kussner, Theodorsen, Helmbold, and the Bessel functions they need.

/// R.T. Jones' approximation of Wagner's function, s = 2 U t / c (semichords):
/// phi(s) = 1 - 0.165 e^(-0.0455 s) - 0.335 e^(-0.3 s).
pub fn wagner(s: f64) -> f64 {
    1.0 - 0.165 * (-0.0455 * s).exp() - 0.335 * (-0.3 * s).exp()
}

/// Two-term approximation of Kussner's function, s in semichords penetrated:
/// psi(s) = 1 - 0.5 e^(-0.13 s) - 0.5 e^(-s).
pub fn kussner(s: f64) -> f64 {
    if s <= 0.0 {
        return 0.0;
    }
    1.0 - 0.5 * (-0.13 * s).exp() - 0.5 * (-s).exp()
}

/// Helmbold's lift slope of a flat wing of aspect ratio A, per radian:
/// 2 pi A / (2 + sqrt(A^2 + 4)).
pub fn helmbold(aspect_ratio: f64) -> f64 {
    let a = aspect_ratio;
    2.0 * std::f64::consts::PI * a / (2.0 + (a * a + 4.0).sqrt())
}

/// Bessel J0, J1, Y0, Y1 at x > 0 from the polynomial approximations of
/// Abramowitz & Stegun 9.4.1-9.4.6 (absolute error below about 1e-7).
#[allow(clippy::approx_constant)] // coefficients as published by A&S
pub fn bessel_jy(x: f64) -> (f64, f64, f64, f64) {
    use std::f64::consts::PI;
    if x <= 3.0 {
        let t = (x / 3.0) * (x / 3.0);
        let poly = |c: &[f64]| c.iter().rev().fold(0.0, |acc, &ci| acc * t + ci);
        let j0 = poly(&[
            1.0, -2.2499997, 1.2656208, -0.3163866, 0.0444479, -0.0039444, 0.0002100,
        ]);
        let y0 = 2.0 / PI * (x / 2.0).ln() * j0
            + poly(&[
                0.36746691,
                0.60559366,
                -0.74350384,
                0.25300117,
                -0.04261214,
                0.00427916,
                -0.00024846,
            ]);
        let j1 = x * poly(&[
            0.5,
            -0.56249985,
            0.21093573,
            -0.03954289,
            0.00443319,
            -0.00031761,
            0.00001109,
        ]);
        let y1 = (2.0 / PI * x * (x / 2.0).ln() * j1
            + poly(&[
                -0.6366198, 0.2212091, 2.1682709, -1.3164827, 0.3123951, -0.0400976, 0.0027873,
            ]))
            / x;
        (j0, j1, y0, y1)
    } else {
        let u = 3.0 / x;
        let poly = |c: &[f64]| c.iter().rev().fold(0.0, |acc, &ci| acc * u + ci);
        let f0 = poly(&[
            0.79788456,
            -0.00000077,
            -0.00552740,
            -0.00009512,
            0.00137237,
            -0.00072805,
            0.00014476,
        ]);
        let th0 = x + poly(&[
            -0.78539816,
            -0.04166397,
            -0.00003954,
            0.00262573,
            -0.00054125,
            -0.00029333,
            0.00013558,
        ]);
        let f1 = poly(&[
            0.79788456,
            0.00000156,
            0.01659667,
            0.00017105,
            -0.00249511,
            0.00113653,
            -0.00020033,
        ]);
        let th1 = x + poly(&[
            -2.35619449,
            0.12499612,
            0.00005650,
            -0.00637879,
            0.00074348,
            0.00079824,
            -0.00029166,
        ]);
        let s = 1.0 / x.sqrt();
        (
            s * f0 * th0.cos(),
            s * f1 * th1.cos(),
            s * f0 * th0.sin(),
            s * f1 * th1.sin(),
        )
    }
}

/// Theodorsen's function C(k) = H1(k) / (H1(k) + i H0(k)) (Hankel functions of the
/// second kind, H_n = J_n - i Y_n), returned as (F, G) = (Re C, Im C). k > 0.
pub fn theodorsen(k: f64) -> (f64, f64) {
    let (j0, j1, y0, y1) = bessel_jy(k);
    // H1 = j1 - i y1; H0 = j0 - i y0; i H0 = y0 + i j0.
    let (nr, ni) = (j1, -y1);
    let (dr, di) = (j1 + y0, -y1 + j0);
    let d2 = dr * dr + di * di;
    ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2)
}

/// Theodorsen lift coefficient of a plate heaving as h = h0 sin(omega t) (+z up):
/// CL = -2 pi C(k) h'/U - pi b h''/U^2, b = c/2, k = omega b / U.
/// Returns (amplitude, phase) of CL(t) = amplitude sin(omega t + phase), phase in rad.
pub fn theodorsen_heave(h0: f64, chord: f64, speed: f64, k: f64) -> (f64, f64) {
    let b = 0.5 * chord;
    let omega = k * speed / b;
    let (f, g) = theodorsen(k);
    // h = h0 Im(e^{i w t}), h' = i w h, h'' = -w^2 h (phasors on e^{i w t}).
    // CL phasor = -2 pi C (i w h0)/U + pi b w^2 h0 / U^2.
    let cr = 2.0 * std::f64::consts::PI * omega * h0 / speed;
    let re = cr * g + std::f64::consts::PI * b * omega * omega * h0 / (speed * speed);
    let im = -cr * f;
    ((re * re + im * im).sqrt(), im.atan2(re))
}

/// Theodorsen lift coefficient of a plate pitching as alpha = alpha0 sin(omega t) (nose
/// up) about the point x = a b aft of mid-chord (a = -1/2: quarter chord):
/// CL = pi b alpha'/U - pi a b^2 alpha''/U^2 + 2 pi C(k) (alpha + b (1/2 - a) alpha'/U),
/// in phasor form CL = alpha0 [ i pi k + pi a k^2 + 2 pi C(k) (1 + i k (1/2 - a)) ], k = omega b / U
/// (Theodorsen 1935 with lift positive up; Bisplinghoff, Ashley & Halfman eq. 5-311).
/// Returns (amplitude, phase) of CL(t) = amplitude sin(omega t + phase), phase in rad.
pub fn theodorsen_pitch(alpha0: f64, k: f64, a: f64) -> (f64, f64) {
    use std::f64::consts::PI;
    let (f, g) = theodorsen(k);
    // 2 pi C (1 + i k (1/2 - a)) with C = f + i g.
    let m = k * (0.5 - a);
    let cr = 2.0 * PI * (f - g * m);
    let ci = 2.0 * PI * (g + f * m);
    let re = alpha0 * (PI * a * k * k + cr);
    let im = alpha0 * (PI * k + ci);
    ((re * re + im * im).sqrt(), im.atan2(re))
}

/// A typical section (pitch and plunge about an elastic axis) in the nondimensional
/// parameters of Bisplinghoff, Ashley & Halfman ch. 9 and Hodges & Pierce ch. 5;
/// b is the semichord.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TypicalSection {
    /// Elastic axis aft of mid-chord, in semichords (a = -1/2: quarter chord).
    pub a: f64,
    /// Centre of mass aft of the elastic axis, in semichords (x_theta = e - a).
    pub x_theta: f64,
    /// Squared radius of gyration about the elastic axis over b^2: I_theta / (m b^2).
    pub r2: f64,
    /// Uncoupled plunge over pitch frequency, omega_h / omega_theta.
    pub sigma: f64,
    /// Mass ratio m / (pi rho b^2), m the mass per unit span of the plunging part.
    pub mu: f64,
}

/// The flutter point of a typical section: the lowest speed at which one of its
/// aeroelastic modes is undamped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlutterPoint {
    /// Flutter speed over b omega_theta.
    pub speed: f64,
    /// Flutter frequency over omega_theta.
    pub frequency: f64,
    /// Reduced frequency omega b / U at flutter.
    pub k: f64,
}

/// The structural damping g each mode of the section needs for neutral harmonic
/// motion at reduced frequency `k`, with its frequency over omega_theta (the
/// k-method): the roots Omega = (omega_theta / omega)^2 (1 + i g) of the flutter
/// determinant of the section with Theodorsen's loads (h down, theta nose up):
/// m h'' + S theta'' + k_h (1 + i g) h = -L, S h'' + I theta'' + k_theta (1 + i g) theta = M.
/// g > 0: the mode needs damping it does not have; g = 0 at the flutter point.
pub fn section_damping(s: &TypicalSection, k: f64) -> [(f64, f64); 2] {
    use num_complex::Complex64 as C;
    let (f, g) = theodorsen(k);
    let c = C::new(f, g);
    let i = C::i();
    let a = s.a;
    // Loads over pi rho b^3 omega^2 (lift) and pi rho b^4 omega^2 (moment), per unit
    // amplitude of xi = h / b and theta (Theodorsen 1935, harmonic form).
    let l_h = -1.0 + 2.0 * i * c / k;
    let l_t = a + i / k + 2.0 * c / (k * k) + 2.0 * i * c * (0.5 - a) / k;
    let m_h = -a + 2.0 * i * (a + 0.5) * c / k;
    let m_t = (0.125 + a * a) - (0.5 - a) * i / k
        + 2.0 * (a + 0.5) * c * (1.0 / (k * k) + (0.5 - a) * i / k);
    // det [[sigma^2 Omega + p, q], [r, r2 Omega + t]] = 0, a quadratic in Omega.
    let p = -1.0 + l_h / s.mu;
    let q = -s.x_theta + l_t / s.mu;
    let r = -s.x_theta - m_h / s.mu;
    let t = -s.r2 - m_t / s.mu;
    let (qa, qb, qc) = (
        s.sigma * s.sigma * s.r2,
        s.sigma * s.sigma * t + p * s.r2,
        p * t - q * r,
    );
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    let roots = [(-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa)];
    roots.map(|om| (om.im / om.re, 1.0 / om.re.sqrt()))
}

/// The flutter point of a typical section by the k-method ([`section_damping`]):
/// k swept down from 2 (low speed) in steps of 0.5 %, the first sign change of g
/// from negative to positive on either mode refined by bisection. Modes are paired
/// across k by frequency, which the k-method keeps apart for sections like the
/// Hodges & Pierce example. `None` if no mode flutters for k down to 0.01.
pub fn section_flutter(s: &TypicalSection) -> Option<FlutterPoint> {
    let by_freq = |k: f64| {
        let mut m = section_damping(s, k);
        m.sort_by(|x, y| x.1.total_cmp(&y.1));
        m
    };
    let mut k_hi = 2.0;
    let mut prev = by_freq(k_hi);
    while k_hi > 0.01 {
        let k_lo = k_hi * 0.995;
        let next = by_freq(k_lo);
        for mode in 0..2 {
            if prev[mode].0 < 0.0 && next[mode].0 >= 0.0 {
                let (mut hi, mut lo) = (k_hi, k_lo);
                for _ in 0..60 {
                    let mid = 0.5 * (hi + lo);
                    if by_freq(mid)[mode].0 < 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let k = 0.5 * (hi + lo);
                let frequency = by_freq(k)[mode].1;
                return Some(FlutterPoint {
                    speed: frequency / k,
                    frequency,
                    k,
                });
            }
        }
        prev = next;
        k_hi = k_lo;
    }
    None
}
