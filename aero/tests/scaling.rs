//! Scale-aware defaults: the same case scaled by 0.1 and by 10 (every length: chord,
//! span, heave amplitude, ground height; and the time with it, at the same speed and
//! reduced frequency) gives the same coefficients, because every length default (the
//! vortex core's radius, the aero step) follows the lattice. A core fixed in metres
//! does not: the counter-check shows the test can fail.
use wingdyn_aero::{run_prescribed, AeroConfig};

/// The seed's harmonic heave at k = 0.3 near the ground (h/c = 0.25), free wake,
/// `scale` times its size, with the default core unless `core` gives one, the wake's
/// influences summed directly (`direct`) or by the default treecode.
fn case(scale: f64, core: Option<f64>, direct: bool) -> AeroConfig {
    let path = format!(
        "{}/../cases/aero-ar4-heave-k0.3-h0.25.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).expect("bundled case");
    let core_table = "[aero.core]\nkind = \"vatistas\"\nradius = 0.02\n";
    assert!(text.contains(core_table), "the case's core table changed");
    let core = core.map_or(String::new(), |r| {
        format!("[aero.core]\nkind = \"vatistas\"\nradius = {r}\n")
    });
    let mut text = text.replace(core_table, &core);
    for (from, value) in [
        ("root = 1.0, tip = 1.0", None),
        ("span = 4.0", Some(4.0)),
        ("heave_amplitude = 0.05", Some(0.05)),
        ("height = 0.25", Some(0.25)),
        ("t_end = 2.0944", Some(2.0944)),
    ] {
        assert!(text.contains(from), "the case has no `{from}`");
        let to = match value {
            None => format!("root = {scale}, tip = {scale}"),
            Some(v) => format!("{} = {}", from.split(" = ").next().unwrap_or(""), v * scale),
        };
        text = text.replace(from, &to);
    }
    if direct {
        assert!(!text.contains("[aero.summation]"));
        text.push_str("\n[aero.summation]\nkind = \"direct\"\n");
    }
    AeroConfig::from_case_str(&text).expect("scaled case")
}

fn coefficients(cfg: &AeroConfig) -> [Vec<f64>; 3] {
    let h = run_prescribed(cfg).expect("run");
    [h.cl, h.cdi, h.cm]
}

/// Largest difference of the coefficient histories over the largest |coefficient|.
fn relative(a: &[Vec<f64>; 3], b: &[Vec<f64>; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert_eq!(x.len(), y.len(), "the same number of steps");
            let scale = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            x.iter()
                .zip(y)
                .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()))
                / scale
        })
        .fold(0.0, f64::max)
}

/// Scaled by 0.1 and 10, the coefficients equal the case's own to round-off over the
/// 84 free-wake steps with the direct sum (measured 4.5e-15 and 6.1e-15; the scaled
/// lengths are not exact in binary, hence the bound 1e-12). With the default treecode
/// they agree within its load accuracy instead (1e-5: the bound the issue asks of the
/// treecode's loads is 1e-4; measured below), since round-off in a scaled length can
/// tip a cluster's acceptance test the other way. With the core fixed in metres they
/// move by the whole coefficient (1.2 at a tenth of the size).
#[test]
fn a_case_scaled_by_a_tenth_or_ten_gives_the_same_coefficients() {
    let base = coefficients(&case(1.0, None, true));
    let tree = coefficients(&case(1.0, None, false));
    for scale in [0.1, 10.0] {
        let d = relative(&base, &coefficients(&case(scale, None, true)));
        let t = relative(&tree, &coefficients(&case(scale, None, false)));
        eprintln!("scale {scale}: coefficients within {d:.2e} (direct), {t:.2e} (treecode)");
        assert!(d < 1e-12, "scale {scale}: {d:e}");
        assert!(t < 1e-5, "scale {scale}, treecode: {t:e}");
    }
    // The same at a tenth of the size with the core fixed at the full-size case's
    // 0.02 m (now 80 % of the smallest panel edge): the coefficients move by far more.
    let fixed = relative(&base, &coefficients(&case(0.1, Some(0.02), true)));
    eprintln!("scale 0.1, core fixed at 0.02 m: {fixed:.2e}");
    assert!(fixed > 1e-2, "{fixed:e}");
}
