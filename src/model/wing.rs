//! A wing (or any straight cantilever) as a chain of rigid boxes joined by
//! universal joints with bending and torsion springs.
//!
//! Geometry: the elastic axis is the global `y` axis (span), at height `z0`;
//! chord along `x` (aft), normal along `z` (up). Body `i` spans
//! `[y_i, y_i + h]` and carries the slots `P_i` (inboard joint point, shared with
//! its parent), `P_(i+1)`, its chord unit vector `c_i` and normal `n_i`.
//!
//! Discretization (why it converges at second order): the chain is a Hencky bar
//! chain with distributed segment inertia. An interior joint at `y_j` stands for
//! the beam between the segment midpoints on either side, `[y_j - h/2, y_j + h/2]`,
//! so its spring is `k = 1 / integral dy / EI` over that interval (`EI / h` for a
//! uniform beam); the clamp joint stands for `[y_0, y_0 + h/2]` only, so it gets
//! `2 EI / h`. With that clamp spring the strain energy is a midpoint-rule
//! approximation of the beam's and the frequencies converge as `1/N^2`; with
//! `EI / h` at the clamp they would converge only as `1/N`. The same holds for
//! torsion with `GJ`.
use nalgebra::{Matrix3, Vector3};

use super::{
    Bilinear, Body, Joint, JointAngle, JointCoord, JointKind, Model, ModelError, Motion, Root,
    SlotKind, SlotSum, ROOT,
};

/// How the chain is held at its root.
#[derive(Debug, Clone, PartialEq)]
pub enum RootKind {
    /// The first body is rigid with the fuselage (the seed paper's body 2); its mass
    /// properties are kept for reference but it moves as prescribed. The clamp joint
    /// is at its outboard end.
    WeldedBody,
    /// A massless ground at `y = 0`; every body is flexible and the clamp joint is
    /// at `y = 0`.
    Ground,
}

/// Mass properties of one body, about its centre of mass, in body axes
/// (chordwise x, spanwise y, normal z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMass {
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia about the centre of mass (kg m^2):
    /// [chordwise axis, spanwise axis, normal axis].
    pub inertia: [f64; 3],
    /// Chordwise offset of the centre of mass aft of the elastic axis (m).
    pub cg_offset: f64,
}

/// A fully resolved chain: what the case's wing generator produces.
#[derive(Debug, Clone)]
pub struct ChainSpec {
    /// Length of each body along the span (m).
    pub lengths: Vec<f64>,
    /// Mass properties per body.
    pub masses: Vec<BodyMass>,
    /// Root treatment.
    pub root: RootKind,
    /// Bending and torsional stiffness along the span.
    pub stiffness: Stiffness,
    /// Damping on joint rates as a fraction of stiffness (s): c = beta k.
    pub stiffness_damping: f64,
    /// Height of the elastic axis (m).
    pub z0: f64,
    /// Root motion.
    pub motion: Motion,
    /// Gravity (m/s^2).
    pub gravity: Vector3<f64>,
}

/// Section stiffness along the span.
#[derive(Debug, Clone, PartialEq)]
pub enum Stiffness {
    /// Constant EI and GJ (N m^2).
    Uniform {
        /// Bending stiffness about the chord axis (N m^2).
        ei: f64,
        /// Torsional stiffness (N m^2).
        gj: f64,
    },
    /// A thin-walled rectangular spar box (skins and webs of one thickness).
    Box(BoxSection),
}

/// A thin-walled rectangular spar box whose width is a fixed fraction of the local
/// chord and whose depth is the local wing thickness, both linear in span.
///
/// `I = 2 b t_s (t/2)^2 + 2 t_s t^3 / 12` (two skins as flanges plus two webs, thin
/// walls), `J = 4 A^2 t_s / (2 (b + t))` with `A = b t` (Bredt-Batho, single cell).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSection {
    /// Chord at the wing root, y = 0 (m).
    pub root_chord: f64,
    /// Tip chord / root chord.
    pub taper: f64,
    /// Semi-span (m).
    pub semi_span: f64,
    /// Section depth at the root (m).
    pub thickness_root: f64,
    /// Section depth at the tip (m).
    pub thickness_tip: f64,
    /// Skin (and web) thickness (m).
    pub skin: f64,
    /// Box width as a fraction of the local chord.
    pub box_width_fraction: f64,
    /// Young's modulus (Pa).
    pub young: f64,
    /// Shear modulus (Pa).
    pub shear: f64,
}

impl BoxSection {
    /// Local chord (m).
    pub fn chord(&self, y: f64) -> f64 {
        self.root_chord * (1.0 - (1.0 - self.taper) * (y / self.semi_span).clamp(0.0, 1.0))
    }
    /// Local depth (m).
    pub fn thickness(&self, y: f64) -> f64 {
        let eta = (y / self.semi_span).clamp(0.0, 1.0);
        self.thickness_root + (self.thickness_tip - self.thickness_root) * eta
    }
    /// (EI, GJ) at span station y.
    pub fn at(&self, y: f64) -> (f64, f64) {
        let b = self.box_width_fraction * self.chord(y);
        let t = self.thickness(y);
        let ts = self.skin;
        let i = 2.0 * b * ts * (0.5 * t).powi(2) + 2.0 * ts * t.powi(3) / 12.0;
        let a = b * t;
        let j = 4.0 * a * a * ts / (2.0 * (b + t));
        (self.young * i, self.shear * j)
    }
}

impl Stiffness {
    /// (EI, GJ) at span station y.
    pub fn at(&self, y: f64) -> (f64, f64) {
        match self {
            Stiffness::Uniform { ei, gj } => (*ei, *gj),
            Stiffness::Box(b) => b.at(y),
        }
    }
}

/// Flexibility-weighted spring over `[a, b]`: `k = 1 / integral dy / S(y)` by
/// 16-point composite Simpson (exact enough for smooth S).
fn spring_over(a: f64, b: f64, s: &dyn Fn(f64) -> f64) -> f64 {
    let n = 16;
    let h = (b - a) / n as f64;
    let mut sum = 1.0 / s(a) + 1.0 / s(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w / s(a + i as f64 * h);
    }
    1.0 / (sum * h / 3.0)
}

/// Slot indices of the chain, for users of the model (output, aero mapping).
#[derive(Debug, Clone, Default)]
pub struct ChainSlots {
    /// Joint/end points `P_0 .. P_N` along the elastic axis.
    pub points: Vec<usize>,
    /// Chord vector of each body.
    pub chord: Vec<usize>,
    /// Normal vector of each body.
    pub normal: Vec<usize>,
    /// Index of the first flexible body.
    pub first_flexible: usize,
}

/// Build the chain model.
pub fn build_chain(spec: &ChainSpec) -> Result<(Model, ChainSlots), ModelError> {
    let nb = check_spec(spec)?;
    let mut kinds = Vec::new();
    let mut names = Vec::new();
    let mut q = Vec::new();
    let mut add = |kind: SlotKind, name: String, v: Vector3<f64>| {
        kinds.push(kind);
        names.push(name);
        q.extend_from_slice(v.as_slice());
        kinds.len() - 1
    };
    let mut y = vec![0.0];
    for l in &spec.lengths {
        y.push(y.last().copied().unwrap_or(0.0) + l);
    }
    let points: Vec<usize> = (0..=nb)
        .map(|i| {
            add(
                SlotKind::Point,
                format!("P{i}"),
                Vector3::new(0.0, y[i], spec.z0),
            )
        })
        .collect();
    let chord: Vec<usize> = (0..nb)
        .map(|i| add(SlotKind::Vector, format!("c{i}"), Vector3::x()))
        .collect();
    let normal: Vec<usize> = (0..nb)
        .map(|i| add(SlotKind::Vector, format!("n{i}"), Vector3::z()))
        .collect();
    let ground = if spec.root == RootKind::Ground {
        Some([
            add(SlotKind::Vector, "ground_span".into(), Vector3::y()),
            add(SlotKind::Vector, "ground_chord".into(), Vector3::x()),
            add(SlotKind::Vector, "ground_normal".into(), Vector3::z()),
        ])
    } else {
        None
    };

    let mut bodies = Vec::new();
    for i in 0..nb {
        let m = spec.masses[i];
        let cg = Vector3::new(m.cg_offset, 0.5 * (y[i] + y[i + 1]), spec.z0);
        let inertia = Matrix3::from_diagonal(&Vector3::from(m.inertia));
        bodies.push(Body::new(
            &format!("body{i}"),
            points[i],
            [points[i + 1], chord[i], normal[i]],
            &kinds,
            &q,
            m.mass,
            cg,
            inertia,
        )?);
    }
    let first_flexible = match spec.root {
        RootKind::WeldedBody => 1,
        RootKind::Ground => 0,
    };
    let (root_body, root_slots) = match (spec.root.clone(), ground) {
        (RootKind::Ground, Some(g)) => (None, vec![points[0], g[0], g[1], g[2]]),
        _ => (Some(0), vec![points[0], points[1], chord[0], normal[0]]),
    };
    let chain = Chain {
        y: &y,
        points: &points,
        chord: &chord,
        ground,
        first_flexible,
    };
    let joints = (first_flexible..nb)
        .map(|c| chain_joint(spec, &chain, c))
        .collect::<Result<Vec<_>, _>>()?;
    let root = Root {
        slots: root_slots,
        motion: spec.motion.clone(),
        axis: 2,
    };
    let model = Model::new(
        kinds,
        names,
        q,
        bodies,
        root_body,
        root,
        joints,
        spec.gravity,
    )?;
    Ok((
        model,
        ChainSlots {
            points,
            chord,
            normal,
            first_flexible,
        },
    ))
}

/// Check the chain specification; returns the number of bodies.
fn check_spec(spec: &ChainSpec) -> Result<usize, ModelError> {
    let nb = spec.lengths.len();
    if nb == 0 {
        return Err(ModelError::invalid("wing.bodies", 0, ">= 1 body"));
    }
    if spec.masses.len() != nb {
        return Err(ModelError::invalid(
            "wing.masses",
            format!("{} entries", spec.masses.len()),
            format!("one per body ({nb})"),
        ));
    }
    for (i, &l) in spec.lengths.iter().enumerate() {
        if !(l.is_finite() && l > 0.0) {
            return Err(ModelError::invalid(
                format!("wing.lengths[{i}]"),
                l,
                "> 0 m",
            ));
        }
    }
    if spec.root == RootKind::WeldedBody && nb < 2 {
        return Err(ModelError::invalid(
            "wing.bodies",
            nb,
            ">= 2 when the root body is welded (at least one flexible body)",
        ));
    }
    Ok(nb)
}

/// The slots of the chain a joint is built from.
struct Chain<'a> {
    /// Span stations of the joint/end points (m).
    y: &'a [f64],
    points: &'a [usize],
    chord: &'a [usize],
    /// The ground's span, chord and normal vectors of a clamped chain.
    ground: Option<[usize; 3]>,
    first_flexible: usize,
}

/// The universal joint at the inboard end of body `c`: bending about the parent's
/// chord, torsion about the body's span, springs from the section stiffness over
/// the half bodies on either side of the joint.
fn chain_joint(spec: &ChainSpec, chain: &Chain, c: usize) -> Result<Joint, ModelError> {
    let Chain {
        y,
        points,
        chord,
        ground,
        first_flexible,
    } = *chain;
    let span_dir = |i: usize| SlotSum::between(points[i], points[i + 1], 1.0 / spec.lengths[i]);
    let ei_gj = |y: f64| spec.stiffness.at(y);
    let yj = y[c];
    let h_in = if c == first_flexible {
        0.0
    } else {
        0.5 * spec.lengths[c - 1]
    };
    let h_out = 0.5 * spec.lengths[c];
    let ei = |s: f64| ei_gj(s).0;
    let gj = |s: f64| ei_gj(s).1;
    for (field, f) in [("EI", &ei as &dyn Fn(f64) -> f64), ("GJ", &gj)] {
        let v = f(yj);
        // Zero is allowed (a free joint: pendulums, mechanisms).
        if !(v.is_finite() && v >= 0.0) {
            return Err(ModelError::invalid(
                format!("wing.stiffness.{field}(y = {yj})"),
                v,
                ">= 0 N m^2",
            ));
        }
    }
    let kb = spring_over(yj - h_in, yj + h_out, &ei);
    let kt = spring_over(yj - h_in, yj + h_out, &gj);
    let (parent, parent_span, parent_chord) = if c == first_flexible {
        match ground {
            Some(g) => (ROOT, SlotSum::slot(g[0]), SlotSum::slot(g[1])),
            None => (ROOT, span_dir(0), SlotSum::slot(chord[0])),
        }
    } else {
        (c - 1, span_dir(c - 1), SlotSum::slot(chord[c - 1]))
    };
    let axis1 = parent_chord.clone();
    let axis2 = span_dir(c);
    Ok(Joint {
        name: format!("J{c}"),
        kind: JointKind::Universal,
        parent,
        child: c,
        point: Vector3::new(0.0, y[c], spec.z0),
        axes: vec![Vector3::x(), Vector3::y()],
        coords: vec![
            JointCoord::Angle(JointAngle {
                a: parent_span,
                b: span_dir(c),
                axis: axis1.clone(),
            }),
            JointCoord::Angle(JointAngle {
                a: parent_chord,
                b: SlotSum::slot(chord[c]),
                axis: axis2.clone(),
            }),
        ],
        // The joint point is a slot of both bodies: only the axis row.
        bilinear: vec![Bilinear {
            a: axis1,
            b: axis2,
            c: 0.0,
        }],
        linear: vec![],
        stiffness: vec![kb, kt],
        damping: vec![spec.stiffness_damping * kb, spec.stiffness_damping * kt],
        rest: vec![0.0, 0.0],
    })
}

/// A uniform straight cantilever of length `length` clamped to ground at `y = 0`,
/// cut into `n` equal bodies: bending stiffness `ei`, torsional stiffness `gj`
/// (N m^2), mass per length `m` (kg/m) and polar mass moment of inertia per length
/// `ip` (kg m), centre of mass on the elastic axis. Rotary inertia of the section
/// about the chord axis is left out (Euler-Bernoulli); the segments' own
/// `m h^3 / 12` is their distributed mass.
pub fn uniform_cantilever(n: usize, length: f64, ei: f64, gj: f64, m: f64, ip: f64) -> ChainSpec {
    let h = length / n as f64;
    let own = m * h.powi(3) / 12.0;
    ChainSpec {
        lengths: vec![h; n],
        masses: vec![
            BodyMass {
                mass: m * h,
                inertia: [own, ip * h, own + ip * h],
                cg_offset: 0.0,
            };
            n
        ],
        root: RootKind::Ground,
        stiffness: Stiffness::Uniform { ei, gj },
        stiffness_damping: 0.0,
        z0: 0.0,
        motion: Motion::Fixed,
        gravity: Vector3::zeros(),
    }
}
