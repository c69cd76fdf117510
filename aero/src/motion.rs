//! Prescribed rigid motion: heave h(t) (+z) and pitch theta(t) (nose up) about a
//! spanwise axis through a pivot.

use crate::config::MotionConfig;
use crate::table::interp;

/// Heave and pitch and their rates at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigidState {
    /// Heave h, m (+z).
    pub heave: f64,
    /// Heave rate, m/s.
    pub heave_rate: f64,
    /// Pitch theta, rad (nose up, i.e. positive about +y).
    pub pitch: f64,
    /// Pitch rate, rad/s.
    pub pitch_rate: f64,
}

/// Rigid motion evaluated from the configuration; `omega` already resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidMotion {
    cfg: MotionConfig,
    omega: f64,
    /// Pitch axis point, m.
    pub pivot: [f64; 3],
}

impl RigidMotion {
    /// `ref_chord` and `speed` resolve a reduced frequency (omega = 2 U k / c);
    /// `default_pivot` is used when the motion gives none.
    pub fn new(cfg: &MotionConfig, speed: f64, ref_chord: f64, default_pivot: [f64; 3]) -> Self {
        let (omega, pivot) = match cfg {
            MotionConfig::Fixed => (0.0, None),
            MotionConfig::Harmonic {
                omega,
                reduced_frequency,
                pivot,
                ..
            } => (
                omega.unwrap_or_else(|| 2.0 * speed * reduced_frequency.unwrap_or(0.0) / ref_chord),
                *pivot,
            ),
            MotionConfig::Table { pivot, .. } => (0.0, *pivot),
        };
        RigidMotion {
            cfg: cfg.clone(),
            omega,
            pivot: pivot.unwrap_or(default_pivot),
        }
    }

    /// Circular frequency of a harmonic motion, rad/s (0 otherwise).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Heave, pitch and rates at time t.
    pub fn state(&self, t: f64) -> RigidState {
        match &self.cfg {
            MotionConfig::Fixed => RigidState::default(),
            MotionConfig::Harmonic {
                heave_amplitude,
                pitch_amplitude_deg,
                pitch_phase_deg,
                ..
            } => {
                let w = self.omega;
                let th0 = pitch_amplitude_deg.to_radians();
                let ph = pitch_phase_deg.to_radians();
                RigidState {
                    heave: heave_amplitude * (w * t).sin(),
                    heave_rate: heave_amplitude * w * (w * t).cos(),
                    pitch: th0 * (w * t + ph).sin(),
                    pitch_rate: th0 * w * (w * t + ph).cos(),
                }
            }
            MotionConfig::Table {
                time,
                heave,
                pitch_deg,
                ..
            } => {
                // Rates: nodal slopes by central differences (one-sided at the ends),
                // linearly interpolated, so the rate is continuous (a piecewise-constant
                // rate would make dGamma/dt noisy); zero outside the table.
                let slope = |y: &[f64]| -> f64 {
                    let n = time.len().min(y.len());
                    if n < 2 || t < time[0] || t > time[n - 1] {
                        return 0.0;
                    }
                    let d: Vec<f64> = (0..n)
                        .map(|k| {
                            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                            (y[b] - y[a]) / (time[b] - time[a])
                        })
                        .collect();
                    interp(&time[..n], &d, t)
                };
                let pitch_rad: Vec<f64> = pitch_deg.iter().map(|p| p.to_radians()).collect();
                RigidState {
                    heave: interp(time, heave, t),
                    heave_rate: slope(heave),
                    pitch: interp(time, &pitch_rad, t),
                    pitch_rate: slope(&pitch_rad),
                }
            }
        }
    }

    /// Move the base lattice: x = pivot + R(theta)(x0 - pivot) + h e_z, and the node
    /// velocities v = omega_y e_y x (x - pivot) + h' e_z.
    pub fn apply(&self, base: &[[f64; 3]], t: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let s = self.state(t);
        let (sn, cs) = s.pitch.sin_cos();
        let p = self.pivot;
        let mut nodes = Vec::with_capacity(base.len());
        let mut vel = Vec::with_capacity(base.len());
        for q in base {
            let dx = q[0] - p[0];
            let dz = q[2] - p[2];
            let rx = dx * cs + dz * sn;
            let rz = -dx * sn + dz * cs;
            nodes.push([p[0] + rx, q[1], p[2] + rz + s.heave]);
            // omega = (0, q, 0): omega x r = (q rz, 0, -q rx)
            vel.push([s.pitch_rate * rz, 0.0, -s.pitch_rate * rx + s.heave_rate]);
        }
        (nodes, vel)
    }
}
