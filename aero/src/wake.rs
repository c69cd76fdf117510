//! Wake storage of one surface.
//!
//! The wake is a grid of vortex rings behind the trailing edge. Line 0 is the wing's
//! trailing ring line at the current step (derived from the wing geometry, not stored);
//! stored lines 1..=rows follow, newest first. Ring row k (0-based) lies between line k
//! and line k + 1 and keeps the circulation it was shed with (Kelvin).

/// Wake of one surface.
#[derive(Debug, Clone, Default)]
pub struct Wake {
    /// Spanwise rings per row.
    pub ns: usize,
    /// Stored lines, newest first, (ns + 1) nodes each, m.
    pub lines: Vec<[f64; 3]>,
    /// Ring circulations, row-major (row k, column j at k * ns + j), m^2/s.
    pub gamma: Vec<f64>,
    /// Velocity of each stored node at the previous step (for Adams-Bashforth 2), m/s.
    pub vel_prev: Vec<[f64; 3]>,
    /// Step index at which each stored line was shed.
    pub born: Vec<usize>,
    /// The wing's trailing ring line at the last step (line 0 of the last solve).
    pub last_te_line: Vec<[f64; 3]>,
}

impl Wake {
    /// Empty wake of a surface with `ns` spanwise panels.
    pub fn new(ns: usize) -> Self {
        Wake {
            ns,
            ..Default::default()
        }
    }

    /// Number of ring rows (= stored lines).
    pub fn rows(&self) -> usize {
        self.born.len()
    }

    /// Grid of lines 0..=rows with line 0 = `te_line`, (rows + 1)(ns + 1) nodes.
    pub fn grid_with(&self, te_line: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut g = Vec::with_capacity(te_line.len() + self.lines.len());
        g.extend_from_slice(te_line);
        g.extend_from_slice(&self.lines);
        g
    }

    /// Keep at most `max_rows` rows (drop the oldest).
    pub fn truncate(&mut self, max_rows: usize) {
        if self.rows() > max_rows {
            let nn = self.ns + 1;
            self.lines.truncate(max_rows * nn);
            self.vel_prev.truncate(max_rows * nn);
            self.gamma.truncate(max_rows * self.ns);
            self.born.truncate(max_rows);
        }
    }
}

/// Wake geometry and circulation at one instant, for output.
#[derive(Debug, Clone, PartialEq)]
pub struct WakeSnapshot {
    /// Time of the step after which the snapshot was taken, s.
    pub time: f64,
    /// Index of the surface whose wake this is.
    pub surface: usize,
    /// Spanwise rings per row.
    pub ns: usize,
    /// Ring rows.
    pub rows: usize,
    /// Nodes, (rows + 1)(ns + 1), line-major: line 0 is the wing's trailing ring line of
    /// the step, lines 1.. the wake lines after convection.
    pub nodes: Vec<[f64; 3]>,
    /// Ring circulations, row k column j at k * ns + j, m^2/s.
    pub gamma: Vec<f64>,
}
