//! The matrix-pencil identification (`wingdyn::analysis::identify`) recovers known
//! damped oscillations.
use wingdyn::analysis::identify::{identify, IdentifyError, IdentifyOptions};

/// Two channels of two damped modes (2 Hz, zeta 0.02, growing mode at 5 Hz with
/// zeta -0.01) sampled at 100 Hz for 4 s. Reference: the signal's own parameters;
/// tolerance 1e-8: noise-free exponentials are fitted exactly up to round-off in
/// the SVD of a Hankel matrix whose condition grows with the amplitude ratio.
#[test]
fn recovers_damping_and_frequency_of_exact_exponentials() {
    let dt = 0.01;
    let modes: [(f64, f64, [f64; 2], f64); 2] =
        [(2.0, 0.02, [1.0, 0.3], 0.2), (5.0, -0.01, [0.2, 0.5], 1.1)];
    let signal = |c: usize, t: f64| -> f64 {
        modes
            .iter()
            .map(|(f, z, a, ph)| {
                let w = 2.0 * std::f64::consts::PI * f / (1.0 - z * z).sqrt();
                a[c] * (-z * w * t).exp() * (w * (1.0 - z * z).sqrt() * t + ph).cos()
            })
            .sum()
    };
    let channels: Vec<Vec<f64>> = (0..2)
        .map(|c| (0..400).map(|k| signal(c, k as f64 * dt)).collect())
        .collect();
    let id = identify(&channels, dt, &IdentifyOptions::default()).expect("fit");
    assert_eq!(id.order, 4, "two pole pairs");
    assert!(id.residual < 1e-9, "residual {}", id.residual);
    let mut found = id.modes.clone();
    found.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    for (m, (f, z, a, _)) in found.iter().zip(&modes) {
        assert!((m.frequency_hz - f).abs() < 1e-8, "{m:?}");
        assert!((m.damping_ratio - z).abs() < 1e-8, "{m:?}");
        for (got, want) in m.amplitudes.iter().zip(a) {
            assert!((got - want).abs() < 1e-8, "{m:?}");
        }
        assert!(m.frequency_uncertainty_hz < 1e-8 && m.damping_uncertainty < 1e-8);
    }
    // The growing mode's growth rate is positive, the decaying one's negative.
    assert!(found[1].growth_rate > 0.0 && found[0].growth_rate < 0.0);
}

/// A response that is not a sum of exponentials over the window (a chirp) is fitted
/// with a large stated uncertainty, not a confident wrong answer.
#[test]
fn a_nonstationary_signal_gets_a_large_uncertainty() {
    let dt = 0.01;
    let chirp: Vec<f64> = (0..400)
        .map(|k| {
            let t = k as f64 * dt;
            (2.0 * std::f64::consts::PI * (1.0 + 0.5 * t) * t).sin()
        })
        .collect();
    let id = identify(
        &[chirp],
        dt,
        &IdentifyOptions {
            order: Some(2),
            ..IdentifyOptions::default()
        },
    )
    .expect("fit");
    let m = &id.modes[0];
    assert!(m.frequency_uncertainty_hz > 0.1, "{m:?}");
    assert!(id.residual > 0.1, "residual {}", id.residual);
}

#[test]
fn bad_windows_are_refused() {
    let short = vec![vec![1.0; 5]];
    assert_eq!(
        identify(&short, 0.1, &IdentifyOptions::default()).unwrap_err(),
        IdentifyError::TooShort { samples: 5 }
    );
    let ragged = vec![vec![1.0; 10], vec![1.0; 11]];
    assert!(matches!(
        identify(&ragged, 0.1, &IdentifyOptions::default()),
        Err(IdentifyError::Channels(_))
    ));
    let nan = vec![(0..20)
        .map(|k| if k == 7 { f64::NAN } else { 1.0 })
        .collect()];
    assert!(matches!(
        identify(&nan, 0.1, &IdentifyOptions::default()),
        Err(IdentifyError::NonFinite {
            channel: 0,
            sample: 7,
            ..
        })
    ));
    let zero = vec![vec![0.0; 20]];
    assert_eq!(
        identify(&zero, 0.1, &IdentifyOptions::default()).unwrap_err(),
        IdentifyError::Zero
    );
    let e = identify(
        &[vec![1.0; 20]],
        0.1,
        &IdentifyOptions {
            order: Some(50),
            ..IdentifyOptions::default()
        },
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "order 50: allowed 1 ..= 10 for 20 samples");
}
