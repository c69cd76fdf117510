//! Mechanical energy of the model and the power its dampers dissipate.
use super::Model;

impl Model {
    /// Energies: kinetic `1/2 q'^T M q'`, gravitational potential `-q . Q_gravity`
    /// (exact, since Q_gravity is constant), spring potential
    /// `1/2 k (theta - theta_rest)^2` of the joints plus `1/2 k (L - L0)^2` of the
    /// point-to-point springs, and the potential of the constant point loads (the
    /// time-dependent loads have none).
    pub fn energy(&self, q: &[f64], qd: &[f64]) -> Energy {
        let n = self.nq();
        let mut mqd = vec![0.0; n];
        self.mass_mul(qd, &mut mqd);
        let kinetic = 0.5 * qd.iter().zip(&mqd).map(|(a, b)| a * b).sum::<f64>();
        let gravity: f64 = -q
            .iter()
            .zip(&self.q_gravity)
            .map(|(a, b)| a * b)
            .sum::<f64>();
        let mut loads = vec![0.0; n];
        self.add_point_loads(&mut loads);
        let load: f64 = -q.iter().zip(&loads).map(|(a, b)| a * b).sum::<f64>();
        let mut spring = 0.0;
        for j in &self.joints {
            for (a, coord) in j.coords.iter().enumerate() {
                if j.stiffness[a] != 0.0 {
                    let th = coord.value(q) - j.rest[a];
                    spring += 0.5 * j.stiffness[a] * th * th;
                }
            }
        }
        spring += self.springs.iter().map(|s| s.energy(q)).sum::<f64>();
        Energy {
            kinetic,
            gravity,
            spring,
            load,
        }
    }

    /// Power dissipated by the joint and point-to-point dampers, `sum c theta'^2 +
    /// sum c L'^2` (W).
    pub fn damping_power(&self, q: &[f64], qd: &[f64]) -> f64 {
        let joints: f64 = self
            .joints
            .iter()
            .flat_map(|j| {
                j.coords
                    .iter()
                    .zip(&j.damping)
                    .filter(|(_, c)| **c != 0.0)
                    .map(|(a, c)| c * a.rate(q, qd).powi(2))
            })
            .sum();
        joints + self.springs.iter().map(|s| s.power(q, qd)).sum::<f64>()
    }
}

/// Mechanical energy terms (J).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energy {
    /// Kinetic energy.
    pub kinetic: f64,
    /// Gravitational potential energy.
    pub gravity: f64,
    /// Strain energy of the joint springs.
    pub spring: f64,
    /// Potential of the constant point loads.
    pub load: f64,
}

impl Energy {
    /// Total mechanical energy.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravity + self.spring + self.load
    }
}
