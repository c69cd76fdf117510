//! The one run loop: breaks honoured in coupled runs, typed stop reasons.
use std::cell::RefCell;
use std::rc::Rc;

use wingdyn::case::{Case, Plan};
use wingdyn::formulation::Structural;
use wingdyn::model::{Model, Motion};
use wingdyn::run::{run_coupled_problem, Record, Sink, StopReason};
use wingdyn::solver::{DenseMatrix, Form, Problem, ProblemError};

fn case(name: &str) -> Case {
    let path = format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Case::from_toml(&std::fs::read_to_string(path).expect("bundled case")).expect("valid")
}

/// A structural problem that notes the time of every right-hand-side evaluation.
struct Watched<P> {
    inner: P,
    times: Rc<RefCell<Vec<f64>>>,
}

impl<P: Problem> Problem for Watched<P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn form(&self) -> Form {
        self.inner.form()
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        self.times.borrow_mut().push(t);
        self.inner.rhs(t, y, f)
    }
    fn rhs_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        self.inner.rhs_jacobian(t, y, jac)
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        self.inner.mass()
    }
    fn second_order_coordinates(&self) -> Option<usize> {
        self.inner.second_order_coordinates()
    }
}

impl<P: Structural> Structural for Watched<P> {
    fn model(&self) -> &Model {
        self.inner.model()
    }
    fn model_mut(&mut self) -> &mut Model {
        self.inner.model_mut()
    }
    fn natural(&mut self, t: f64, y: &[f64], q: &mut [f64], qd: &mut [f64]) {
        self.inner.natural(t, y, q, qd)
    }
    fn state_from(&mut self, t: f64, th: &[f64], thd: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.inner.state_from(t, th, thd, q, qd)
    }
    fn project(&mut self, t: f64, y: &mut [f64]) -> Option<f64> {
        self.inner.project(t, y)
    }
}

/// A coupled run whose fuselage heave is a table with knots in the middle of aero
/// steps (aero step 0.025 s, knots at 0.0125, 0.0375 and 0.0625 s): the structural
/// integration runs up to each knot (within the 1e-12 s gap the loop leaves before a
/// break) and restarts exactly on it, so no Dopri5 step straddles a knot. An
/// integration that stepped across would evaluate the right-hand side at the knot
/// itself only by coincidence (its step ends are sums of adaptive step sizes).
#[test]
fn coupled_run_stops_on_the_knots_of_a_motion_table() {
    let mut c = case("paper-wing-heave-ground");
    c.solver.t_end = 0.1;
    let knots = [0.0125, 0.0375, 0.0625];
    c.motion = Motion::Table {
        t: vec![0.0, knots[0], knots[1], knots[2], 0.1],
        s: vec![0.0, 0.01, -0.01, 0.005, 0.0],
    };
    let plan = Plan::from_case(&c).expect("plan");
    let s = plan.structure().expect("structure");
    let aero = plan.coupled_aero().expect("coupled");
    let times = Rc::new(RefCell::new(Vec::new()));
    let mut p = Watched {
        inner: s.start.joint.clone().expect("joint coordinates"),
        times: times.clone(),
    };
    let st = &s.start;
    let y0 = p.state_from(0.0, &st.theta, &st.rates, &st.q, &st.qd);
    let mut recs: Vec<Record> = Vec::new();
    let ended = run_coupled_problem(
        &wingdyn::rk::Dopri5::new(1e-8, 1e-10),
        p,
        &y0,
        (aero, &c.coupling, c.solver.t_end),
        &mut recs,
    );
    assert!(ended.stop.completed(), "{}", ended.stop);
    assert_eq!(recs.len(), 5, "t = 0 and four aero steps");
    let times = times.borrow();
    for tb in knots {
        assert!(times.contains(&tb), "no restart on the knot {tb}");
        let below = times
            .iter()
            .copied()
            .filter(|&t| t < tb)
            .fold(0.0, f64::max);
        assert!(
            tb - below <= 2e-12,
            "the integration below {tb} stopped at {below}"
        );
    }
}

/// Asks to stop after the first record.
struct StopAtOnce(Vec<Record>);

impl Sink for StopAtOnce {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.0.push(r.clone());
        Ok(())
    }
    fn stop_requested(&self) -> bool {
        true
    }
}

/// Refuses every record.
struct Full;

impl Sink for Full {
    fn record(&mut self, _r: &Record) -> Result<(), String> {
        Err("disk full".into())
    }
}

/// How a run ends is a typed reason with its time: completed at t_end, interrupted
/// after the first step, failed with the sink's error at t = 0; the exit codes
/// the command line gives each.
#[test]
fn stop_reasons_are_typed() {
    let mut c = case("shaken-pendulum");
    c.solver.t_end = 0.05;
    let plan = Plan::from_case(&c).expect("plan");
    let mut recs: Vec<Record> = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut recs);
    assert!(matches!(ended.stop, StopReason::Completed { t_end } if t_end == 0.05));
    assert_eq!(
        (ended.stop.status(), ended.stop.exit_code()),
        ("completed", 0)
    );
    assert_eq!(ended.summary.records, recs.len());

    let mut sink = StopAtOnce(Vec::new());
    let ended = wingdyn::run::run(&plan, &mut sink);
    assert!(
        matches!(ended.stop, StopReason::Interrupted { t } if t == 0.0),
        "{}",
        ended.stop
    );
    assert_eq!(
        (ended.stop.status(), ended.stop.exit_code()),
        ("interrupted", 130)
    );
    assert_eq!(sink.0.len(), 1);

    let ended = wingdyn::run::run(&plan, &mut Full);
    match &ended.stop {
        StopReason::Failed { t, error } => {
            assert_eq!(*t, 0.0);
            assert!(error.to_string().contains("disk full"), "{error}");
        }
        other => panic!("expected a failure, got {other}"),
    }
    assert_eq!((ended.stop.status(), ended.stop.exit_code()), ("failed", 1));
}

/// A conservative structure integrated too loosely creates energy, and the run says
/// so (the energy guard of src/run/energy.rs): once, as a warning, when the balance
/// has grown by 5 % of the energy in play, and by failing, with the records so far
/// kept, when it has grown by half of it, rather than end as completed with a wrong
/// answer. The cantilever of cases/cantilever.toml cut to 6 bodies, released from its
/// tip load, with Dopri5 at rtol 1e-2 passes 5 % by t = 1.2 s and 50 % by t = 1.79 s;
/// at the bundled rtol 1e-8 it completes without a warning. Index-3 with IDA at rtol
/// 1e-4 on the same chain (its velocities outside IDA's error test) passes 50 % by
/// t = 0.81 s, and the error names the formulations that control the velocities
/// (when is a matter of round-off: with the start's multipliers from a pivoted LU,
/// which agrees with the reduced `L D L^T` to 3e-13 on such chains, it was t = 2.39
/// s).
#[test]
fn energy_created_by_the_integration_is_flagged() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/cantilever.toml"
    ))
    .expect("bundled case")
    .replace("bodies = 24", "bodies = 6");
    let ended = |solver: &str| {
        let text = text.replace(
            "formulation = { kind = \"joint-coordinates\" }\nbackend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }\nt_end = 2.0",
            solver,
        );
        let case = wingdyn::case::Case::from_toml(&text).expect("valid case");
        let plan = wingdyn::case::Plan::from_case(&case).expect("plan");
        let mut records: Vec<wingdyn::run::Record> = Vec::new();
        let ended = wingdyn::run::run(&plan, &mut records);
        (ended, records.len())
    };
    let run = |solver: &str| {
        let (ended, _) = ended(solver);
        assert!(ended.stop.completed(), "{}", ended.stop);
        ended.summary.warnings
    };
    let fails = |solver: &str, names: &[&str]| {
        let (ended, records) = ended(solver);
        let text = ended.stop.to_string();
        assert!(!ended.stop.completed(), "{solver}: completed");
        for name in ["created energy", "in play"].iter().chain(names) {
            assert!(text.contains(name), "{solver}: {text}");
        }
        assert_eq!(
            ended.summary.warnings.len(),
            1,
            "{:?}",
            ended.summary.warnings
        );
        assert!(ended.summary.warnings[0].contains("energy balance grew"));
        assert!(records > 50, "{solver}: {records} records kept");
    };
    fails(
        "formulation = { kind = \"joint-coordinates\" }\nbackend = { kind = \"dopri5\", rtol = 1e-2, atol = 1e-4 }\nt_end = 2.0",
        &["tighten"],
    );
    #[cfg(feature = "ida")]
    fails(
        "formulation = { kind = \"index-3\" }\nbackend = { kind = \"ida\", rtol = 1e-4, atol = 1e-6 }\nt_end = 10.0",
        &["ggl", "generalized-alpha"],
    );
    let tight = run(
        "formulation = { kind = \"joint-coordinates\" }\nbackend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }\nt_end = 2.0",
    );
    assert!(tight.is_empty(), "{tight:?}");
}
