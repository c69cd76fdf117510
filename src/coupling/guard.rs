//! The guard of a coupled run: it watches the interface residual that the scheme
//! leaves, `|F_n+1 - G_n+1| / |F_n+1|`, where `F_n+1` are the loads of the lattice at
//! the state the structure reached and `G_n+1` the end-of-step loads the scheme
//! assumed (loose: the hold's implied end value `2 F_hold - F_n`; strong: the last
//! iterate). A residual that stays large means the partitioned step is not
//! consistent with the monolithic one, which is how a zero-order hold feeds energy
//! into structural modes near or above the aero step's Nyquist frequency `1/(2 dt)`
//! and grows an oscillation that looks like flutter. The guard warns once, with the
//! figures and the remedy.

/// Aero steps at the start the guard ignores (an impulsive start, the first
/// extrapolations without history).
const SETTLE: usize = 5;
/// Consecutive aero steps above the threshold that trip the guard.
const STREAK: usize = 5;

/// The structural modes an aero step cannot resolve.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Nyquist {
    /// `1 / (2 dt)` (Hz).
    pub frequency: f64,
    /// Natural frequencies above it (Hz), ascending.
    pub modes_above: Vec<f64>,
}

impl Nyquist {
    /// The modes of `frequencies_hz` above the Nyquist frequency of the aero step `dt`.
    pub fn new(dt: f64, frequencies_hz: &[f64]) -> Self {
        let frequency = 0.5 / dt;
        Self {
            frequency,
            modes_above: frequencies_hz
                .iter()
                .copied()
                .filter(|&f| f > frequency)
                .collect(),
        }
    }
}

/// Watches the interface residual of a coupled run.
#[derive(Debug, Clone)]
pub struct Guard {
    threshold: f64,
    nyquist: Nyquist,
    steps: usize,
    streak: usize,
    largest: f64,
    tripped: bool,
}

impl Guard {
    /// A guard tripping at a relative residual `threshold` (0 or less: never).
    pub fn new(threshold: f64, nyquist: Nyquist) -> Self {
        Self {
            threshold,
            nyquist,
            steps: 0,
            streak: 0,
            largest: 0.0,
            tripped: false,
        }
    }

    /// Observe the residual of the step that ended at `t`; the warning, the first
    /// time the residual has stayed above the threshold for a few steps.
    pub fn observe(&mut self, t: f64, residual: f64) -> Option<String> {
        self.steps += 1;
        if self.tripped || self.threshold <= 0.0 || self.steps <= SETTLE {
            return None;
        }
        if residual > self.threshold || !residual.is_finite() {
            self.streak += 1;
            self.largest = self.largest.max(residual);
        } else {
            (self.streak, self.largest) = (0, 0.0);
        }
        if self.streak < STREAK {
            return None;
        }
        self.tripped = true;
        Some(self.message(t))
    }

    /// Whether the guard has tripped.
    pub fn tripped(&self) -> bool {
        self.tripped
    }

    fn message(&self, t: f64) -> String {
        let n = &self.nyquist;
        let modes = if n.modes_above.is_empty() {
            format!(
                "no structural mode of the linearization lies above the aero step's \
                 Nyquist frequency 1/(2 dt) = {:.1} Hz",
                n.frequency
            )
        } else {
            let list: Vec<String> = n
                .modes_above
                .iter()
                .take(6)
                .map(|f| format!("{f:.1}"))
                .collect();
            format!(
                "{} structural modes lie above the aero step's Nyquist frequency \
                 1/(2 dt) = {:.1} Hz ({}{} Hz), where a held load can feed them energy",
                n.modes_above.len(),
                n.frequency,
                list.join(", "),
                if n.modes_above.len() > 6 { ", ..." } else { "" }
            )
        };
        format!(
            "coupling guard at t = {t:.4} s: the loads at the reached structural state differ \
             from those the coupling assumed by up to {:.1} % over {STREAK} aero steps \
             (coupling.guard_residual = {}); {modes}. An oscillation growing from here may \
             be numerical, not flutter. Remedy: coupling.scheme = \"linearized\" (joint \
             coordinates) or \"strong\", a smaller aero step, or stiffness-proportional \
             damping of the high modes (wing.stiffness_damping)",
            100.0 * self.largest,
            self.threshold
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Trips once, after the settling steps and a streak of large residuals, and
    /// names the modes above the Nyquist frequency.
    #[test]
    fn trips_once_on_a_sustained_residual() {
        let ny = Nyquist::new(0.01, &[4.0, 30.0, 60.0, 140.0]);
        assert_eq!(ny.modes_above, vec![60.0, 140.0]);
        let mut g = Guard::new(0.1, ny);
        let mut warnings = Vec::new();
        for k in 0..40 {
            // Large at the start (ignored), then a short burst, then sustained.
            let r = match k {
                0..=4 => 1.0,
                10..=12 => 0.5,
                _ if k >= 20 => 0.3,
                _ => 0.01,
            };
            if let Some(w) = g.observe(k as f64 * 0.01, r) {
                warnings.push((k, w));
            }
        }
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        let (k, w) = &warnings[0];
        assert_eq!(*k, 24, "the fifth step of the sustained residual");
        assert!(w.contains("50.0 Hz") && w.contains("60.0, 140.0"), "{w}");
        assert!(w.contains("30.0 %"), "{w}");
        assert!(g.tripped());
    }

    /// A small residual never trips it, nor does a threshold of 0.
    #[test]
    fn quiet_when_consistent_or_disabled() {
        let mut g = Guard::new(0.1, Nyquist::default());
        assert!((0..100).all(|k| g.observe(k as f64, 0.05).is_none()));
        let mut off = Guard::new(0.0, Nyquist::default());
        assert!((0..100).all(|k| off.observe(k as f64, 5.0).is_none()));
    }
}
