//! The closed-form references themselves.

use wingdyn_aero::theory::{bessel_jy, helmbold, kussner, theodorsen, theodorsen_heave, wagner};

#[test]
fn bessel_functions_match_tables() {
    // Reference: Abramowitz & Stegun, Table 9.1 (10 digits). The polynomial fits
    // (A&S 9.4.1-9.4.6) claim |error| < 1.1e-7 (Y1, small x) and < 5e-8 otherwise; 2e-7
    // leaves headroom for the large-x asymptotic forms.
    let table = [
        (
            0.1,
            0.9975015605,
            0.0499375260,
            -1.5342386514,
            -6.4589510947,
        ),
        (
            0.5,
            0.9384698072,
            0.2422684577,
            -0.4445187335,
            -1.4714723927,
        ),
        (1.0, 0.7651976866, 0.4400505857, 0.0882569642, -0.7812128213),
        (2.0, 0.2238907791, 0.5767248078, 0.5103756726, -0.1070324315),
        (
            5.0,
            -0.1775967713,
            -0.3275791376,
            -0.3085176252,
            0.1478631434,
        ),
        (
            10.0,
            -0.2459357645,
            0.0434727462,
            0.0556711673,
            0.2490154242,
        ),
    ];
    for (x, j0, j1, y0, y1) in table {
        let (a, b, c, d) = bessel_jy(x);
        // 9.4.5 bounds the error of x Y1(x), so Y1's own tolerance is 2e-7 / x for x < 1.
        let tol_y1 = 2e-7 / x.min(1.0);
        for (got, want, name, tol) in [
            (a, j0, "J0", 2e-7),
            (b, j1, "J1", 2e-7),
            (c, y0, "Y0", 2e-7),
            (d, y1, "Y1", tol_y1),
        ] {
            assert!(
                (got - want).abs() < tol,
                "{name}({x}) = {got}, table {want}"
            );
        }
    }
}

#[test]
fn theodorsen_function_matches_tabulated_values() {
    // Reference: Bisplinghoff, Ashley & Halfman, Aeroelasticity, Table 5-1 (F, G to 3-4
    // digits). Tolerance 1.5e-3: the table is rounded to 3 decimals.
    let table = [
        (0.1, 0.8319, -0.1723),
        (0.3, 0.6650, -0.1801),
        (0.5, 0.5979, -0.1507),
        (1.0, 0.5394, -0.1003),
    ];
    for (k, f, g) in table {
        let (cf, cg) = theodorsen(k);
        assert!((cf - f).abs() < 1.5e-3, "F({k}) = {cf}, table {f}");
        assert!((cg - g).abs() < 1.5e-3, "G({k}) = {cg}, table {g}");
    }
    // Quasi-steady limit: C(k) -> 1 as k -> 0 (F(0.001) = 0.999 within 1e-2).
    assert!((theodorsen(0.001).0 - 1.0).abs() < 1e-2);
}

#[test]
fn indicial_functions_and_helmbold_limits() {
    // Wagner starts at 1/2 and tends to 1; Kussner starts at 0 and tends to 1
    // (R.T. Jones / two-term approximations as defined in references.md): exact algebra,
    // tolerance round-off.
    assert!((wagner(0.0) - 0.5).abs() < 1e-12);
    assert!((wagner(1e4) - 1.0).abs() < 1e-12);
    assert!(kussner(0.0).abs() < 1e-12);
    assert!((kussner(1e4) - 1.0).abs() < 1e-12);
    // Helmbold tends to 2 pi as A grows and to pi A / 2 as A -> 0 (slender wing).
    assert!((helmbold(1e6) / (2.0 * std::f64::consts::PI) - 1.0).abs() < 1e-5);
    assert!((helmbold(1e-4) / (std::f64::consts::PI * 1e-4 / 2.0) - 1.0).abs() < 1e-3);
    // Quasi-steady heave: at small k the lift lags the heave by 90 degrees
    // (CL = -2 pi h'/U), amplitude 2 pi omega h0 / U.
    // Pitch about the quarter chord at small k: CL = 2 pi alpha, in phase.
    let (amp, ph) = wingdyn_aero::theory::theodorsen_pitch(0.01, 1e-4, -0.5);
    assert!((amp / (2.0 * std::f64::consts::PI * 0.01) - 1.0).abs() < 1e-3);
    assert!(ph.abs() < 1e-3);
    let (amp, ph) = theodorsen_heave(0.01, 1.0, 10.0, 1e-3);
    let omega = 1e-3 * 10.0 / 0.5;
    assert!((amp / (2.0 * std::f64::consts::PI * omega * 0.01 / 10.0) - 1.0).abs() < 2e-2);
    assert!((ph + std::f64::consts::FRAC_PI_2).abs() < 2e-2);
}

#[test]
fn one_minus_cosine_gust_follows_cs25_341() {
    // Reference: CS-25.341(a): U_ds = U_ref F_g (H/107)^(1/6); w = U_ds/2 (1 - cos(pi s/H))
    // on 0 <= s <= 2H, zero outside; s = x0 + U t - x. Exact algebra, round-off tolerance.
    use wingdyn_aero::gust::{design_gust_velocity, gust_velocity};
    use wingdyn_aero::GustConfig;
    assert!((design_gust_velocity(107.0, 17.07, 1.0) - 17.07).abs() < 1e-12);
    let h = 30.0;
    let uds = design_gust_velocity(h, 17.07, 0.8);
    assert!((uds - 17.07 * 0.8 * (30.0f64 / 107.0).powf(1.0 / 6.0)).abs() < 1e-12);
    let g = GustConfig::OneMinusCosine {
        gradient: h,
        u_ref: Some(17.07),
        alleviation: Some(0.8),
        altitude: 0.0,
        profile: None,
        x0: -5.0,
        allow_any_gradient: false,
    };
    let u = 100.0;
    // Front at x = -5 + U t. At x = 0: s = U t - 5.
    let at = |s: f64| gust_velocity(&g, (u, 1.225), 0.0, (s + 5.0) / u);
    assert_eq!(at(-0.1), 0.0);
    assert!(at(0.0).abs() < 1e-12);
    assert!((at(h) - uds).abs() < 1e-9 * uds);
    assert!((at(0.5 * h) - 0.5 * uds).abs() < 1e-9 * uds);
    assert!(at(2.0 * h + 0.1) == 0.0);
    // Sharp-edged and sinusoidal gusts switch on at the front.
    let s = GustConfig::SharpEdged {
        amplitude: 2.0,
        x0: 1.0,
    };
    assert_eq!(gust_velocity(&s, (10.0, 1.225), 1.5, 0.0), 0.0);
    assert_eq!(gust_velocity(&s, (10.0, 1.225), 1.5, 0.06), 2.0);
    // A true amplitude: the same at any density.
    assert_eq!(gust_velocity(&s, (10.0, 0.4), 1.5, 0.06), 2.0);
}

/// U_ref with altitude and F_g from the flight profile, CS-25.341(a)(5)(i) and
/// (a)(6), and the design velocity as an equivalent airspeed. The table's corners are
/// exact (17.07 m/s at sea level, 13.41 at 15000 ft, 6.36 at 60000 ft, linear in
/// between); F_g is checked against the formula evaluated by hand for an A320-like
/// profile (Z_mo 11918 m, MTOW 78000, MLW 66000, MZFW 62500 kg): F_gz = 0.84360,
/// R1 = 0.84615, R2 = 0.80128, F_gm = sqrt(R2 tan(pi R1 / 4)) = 0.79232, F_g(0) =
/// 0.81796, and 1 at Z_mo. Round-off tolerances (the hand values to 5 digits).
#[test]
fn cs25_reference_velocity_and_alleviation_follow_altitude() {
    use wingdyn_aero::gust::{flight_profile_alleviation, gust_velocity, reference_gust_velocity};
    use wingdyn_aero::{FlightProfile, GustConfig};
    assert!((reference_gust_velocity(0.0) - 17.07).abs() < 1e-12);
    assert!((reference_gust_velocity(4572.0) - 13.41).abs() < 1e-12);
    assert!((reference_gust_velocity(18288.0) - 6.36).abs() < 1e-12);
    assert!((reference_gust_velocity(2286.0) - 0.5 * (17.07 + 13.41)).abs() < 1e-12);
    let p = FlightProfile {
        zmo: 11918.0,
        mtow: 78000.0,
        mlw: 66000.0,
        mzfw: 62500.0,
    };
    assert!((flight_profile_alleviation(&p, 0.0) - 0.81796).abs() < 2e-5);
    assert!((flight_profile_alleviation(&p, 11918.0) - 1.0).abs() < 1e-12);
    assert!((flight_profile_alleviation(&p, 20000.0) - 1.0).abs() < 1e-12);
    let at_altitude = |altitude: f64| GustConfig::OneMinusCosine {
        gradient: 107.0,
        u_ref: None,
        alleviation: None,
        altitude,
        profile: Some(p),
        x0: 0.0,
        allow_any_gradient: false,
    };
    let g = at_altitude(4572.0);
    let fg = flight_profile_alleviation(&p, 4572.0);
    let eas = g.design_velocity().expect("1-cos");
    assert!((eas - 13.41 * fg).abs() < 1e-12);
    // At 4572 m (ISA density 0.7708 kg/m^3) the true gust is faster by sqrt(rho0/rho).
    let (u, rho) = (150.0, 0.7708);
    let peak = gust_velocity(&g, (u, rho), 0.0, 107.0 / u);
    assert!((peak - eas * (1.225_f64 / rho).sqrt()).abs() < 1e-9 * peak);
}

/// The Hodges & Pierce section (Introduction to Structural Dynamics and
/// Aeroelasticity, 2002, sec. 5.5: a = -1/5, e = -1/10, r^2 = 6/25, sigma = 2/5,
/// mu = 20).
fn hodges_pierce() -> wingdyn_aero::theory::TypicalSection {
    wingdyn_aero::theory::TypicalSection {
        a: -0.2,
        x_theta: 0.1,
        r2: 0.24,
        sigma: 0.4,
        mu: 20.0,
    }
}

#[test]
fn typical_section_without_air_has_its_structural_frequencies() {
    // As mu grows the air drops out of the flutter determinant: the roots tend to the
    // free vibration of m h'' + S theta'' + k_h h = 0, S h'' + I theta'' + k_t theta = 0,
    // whose frequencies (over omega_theta) solve
    // (1 - x^2/r^2) w^4 - (1 + sigma^2) w^2 + sigma^2 = 0 with w^2 = omega^2/omega_theta^2
    // (exact algebra), and g -> 0. Tolerance 1e-5: the air's share is O(1/mu), mu = 1e7.
    use wingdyn_aero::theory::section_damping;
    let s = wingdyn_aero::theory::TypicalSection {
        mu: 1e7,
        ..hodges_pierce()
    };
    let (x2, sg2) = (s.x_theta * s.x_theta / s.r2, s.sigma * s.sigma);
    let (qa, qb) = (1.0 - x2, -(1.0 + sg2));
    let d = (qb * qb - 4.0 * qa * sg2).sqrt();
    let mut want = [
        ((-qb - d) / (2.0 * qa)).sqrt(),
        ((-qb + d) / (2.0 * qa)).sqrt(),
    ];
    want.sort_by(f64::total_cmp);
    let mut got = section_damping(&s, 0.3);
    got.sort_by(|x, y| x.1.total_cmp(&y.1));
    for ((g, w), wv) in got.iter().zip(want) {
        assert!(g.abs() < 1e-5, "g = {g}");
        assert!((w - wv).abs() < 1e-5, "frequency {w}, closed form {wv}");
    }
}

#[test]
fn hodges_pierce_section_flutters_where_its_determinant_vanishes() {
    // The k-method's flutter point is a root of the flutter determinant with real
    // Omega = (omega_theta/omega_F)^2: g = 0 there to the bisection's precision, and
    // the damping of that mode changes sign across it. The value itself is Hodges &
    // Pierce's (Fig. 5.4: U_F / (b omega_theta) near 2.2, omega_F / omega_theta near
    // 0.65, read off the plot); the tolerance, 3 %, is the plot's reading precision.
    use wingdyn_aero::theory::{section_damping, section_flutter};
    let s = hodges_pierce();
    let f = section_flutter(&s).expect("the section flutters");
    eprintln!("flutter: {f:?}");
    let at = |k: f64| {
        let mut m = section_damping(&s, k);
        m.sort_by(|x, y| x.1.total_cmp(&y.1));
        m
    };
    let mode = at(f.k)
        .iter()
        .position(|m| (m.1 - f.frequency).abs() < 1e-12)
        .expect("flutter mode");
    assert!(at(f.k)[mode].0.abs() < 1e-9);
    assert!(at(f.k * 1.01)[mode].0 < 0.0 && at(f.k * 0.99)[mode].0 > 0.0);
    assert!(
        (f.speed / 2.2 - 1.0).abs() < 0.03,
        "U_F / (b w_theta) = {}",
        f.speed
    );
    assert!(
        (f.frequency / 0.65 - 1.0).abs() < 0.03,
        "w_F / w_theta = {}",
        f.frequency
    );
}
